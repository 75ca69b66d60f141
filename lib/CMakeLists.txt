# One folder per stage; every .cpp in a stage folder belongs to the library.
# OpenVDB is used only by volume/vdb.cpp and mc peers in bench/.
file(GLOB_RECURSE ISOPARAM_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/volume/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mc/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/network/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/param/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/quality/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/resample/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/multigrid/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/disks/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
file(GLOB_RECURSE ISOPARAM_HEADERS CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/include/isoparam/*.hpp)

add_library(isoparam ${ISOPARAM_SOURCES} ${ISOPARAM_HEADERS})
add_library(isoparam::isoparam ALIAS isoparam)
target_compile_features(isoparam PUBLIC cxx_std_20)
target_include_directories(isoparam
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(isoparam
  PUBLIC TBB::tbb
  PRIVATE Eigen3::Eigen ZLIB::ZLIB PNG::PNG TIFF::TIFF nlohmann_json::nlohmann_json
          $<BUILD_INTERFACE:isoparam_nifti> OpenVDB::openvdb Threads::Threads
          $<BUILD_INTERFACE:isoparam_warnings>)
set_target_properties(isoparam PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME isoparam)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS isoparam EXPORT isoparamTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/isoparam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT isoparamTargets NAMESPACE isoparam:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/isoparam)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/isoparamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/isoparamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/isoparam)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/isoparamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/isoparamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/isoparamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/isoparam)
