# The library's stages, bottom to top, in the order the data flows. Each stage is an object
# library with its public headers in <stage>/include/isoparam/ and its sources in <stage>/;
# it links only the stages below it, so its include path holds only their headers and an
# include that runs upward does not compile. The stages' objects make one library,
# isoparam::isoparam, which is what consumers link (static or shared). Its private
# dependencies are exported for static consumers; nifticlib as isoparam::nifti, which the
# package config (cmake/isoparamConfig.cmake.in) defines. The pictures (viz) are the top
# stage and optional (ISOPARAM_BUILD_VIZ): nothing below them draws, and only they need
# Cairo. The one-include header isoparam.hpp and the generated config.hpp (which says
# whether the pictures are built) are in lib/include, above every stage.
set(ISOPARAM_STAGES)

# isoparam_stage(NAME [STAGES lower stages...] [LIBS external targets...])
function(isoparam_stage name)
  cmake_parse_arguments(S "" "" "STAGES;LIBS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  file(GLOB_RECURSE _hdr CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.hpp)
  set(_t isoparam_${name})
  add_library(${_t} OBJECT ${_src} ${_hdr})
  target_compile_features(${_t} PUBLIC cxx_std_20)
  set_target_properties(${_t} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${_t} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${name}/include>)
  set(_lower)
  foreach(_s ${S_STAGES})
    list(APPEND _lower isoparam_${_s})
  endforeach()
  target_link_libraries(${_t} PUBLIC ${_lower} TBB::tbb
    PRIVATE ${S_LIBS} $<BUILD_INTERFACE:isoparam_warnings>)
  set(ISOPARAM_STAGES ${ISOPARAM_STAGES} ${name} PARENT_SCOPE)
endfunction()

isoparam_stage(util     LIBS nlohmann_json::nlohmann_json)
isoparam_stage(volume   STAGES util LIBS ZLIB::ZLIB $<BUILD_INTERFACE:isoparam_nifti> OpenVDB::openvdb)
isoparam_stage(mesh     STAGES util LIBS $<BUILD_INTERFACE:fmt::fmt-header-only>)
isoparam_stage(mc       STAGES volume mesh)
isoparam_stage(network  STAGES mc)
isoparam_stage(quality  STAGES mesh LIBS nlohmann_json::nlohmann_json)
isoparam_stage(solve    STAGES network LIBS Eigen3::Eigen)
isoparam_stage(disks    STAGES network)
isoparam_stage(resample STAGES solve quality LIBS Eigen3::Eigen nlohmann_json::nlohmann_json PNG::PNG TIFF::TIFF)
isoparam_stage(pipeline STAGES solve disks resample quality LIBS nlohmann_json::nlohmann_json)
# The distributed flatten (docs/distributed.md), only with -DISOPARAM_MPI=ON: MPI and hypre
# are needed by nothing else, so the one-process build never looks for them.
if(ISOPARAM_MPI)  # MPI and hypre are found by the top-level CMakeLists.txt
  add_library(isoparam_hypre INTERFACE)
  target_include_directories(isoparam_hypre SYSTEM INTERFACE ${ISOPARAM_HYPRE_INCLUDE_DIR})
  target_link_libraries(isoparam_hypre INTERFACE ${ISOPARAM_HYPRE_LIBRARY} MPI::MPI_CXX)
  isoparam_stage(distributed STAGES pipeline LIBS isoparam_hypre)
  # Its header names MPI_Comm: MPI is public.
  target_link_libraries(isoparam_distributed PUBLIC MPI::MPI_CXX)
endif()
if(ISOPARAM_BUILD_VIZ)
  isoparam_stage(viz    STAGES pipeline LIBS PkgConfig::CAIRO)
  set(ISOPARAM_WITH_VIZ 1)
  set(_cairo PkgConfig::CAIRO)
else()
  set(ISOPARAM_WITH_VIZ 0)
  set(_cairo)
endif()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/include/isoparam/config.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/include/isoparam/config.hpp @ONLY)

set(_objects)
set(_includes)
foreach(_s ${ISOPARAM_STAGES})
  list(APPEND _objects $<TARGET_OBJECTS:isoparam_${_s}>)
  list(APPEND _includes $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${_s}/include>)
endforeach()

add_library(isoparam ${_objects})
add_library(isoparam::isoparam ALIAS isoparam)
target_compile_features(isoparam PUBLIC cxx_std_20)
target_include_directories(isoparam PUBLIC ${_includes}
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(isoparam
  PUBLIC TBB::tbb
  PRIVATE Eigen3::Eigen ZLIB::ZLIB PNG::PNG TIFF::TIFF ${_cairo}
          nlohmann_json::nlohmann_json
          $<BUILD_INTERFACE:isoparam_nifti> $<INSTALL_INTERFACE:isoparam::nifti>
          OpenVDB::openvdb Threads::Threads)
if(ISOPARAM_MPI)
  target_link_libraries(isoparam PUBLIC MPI::MPI_CXX PRIVATE $<BUILD_INTERFACE:isoparam_hypre>
                                 $<INSTALL_INTERFACE:${ISOPARAM_HYPRE_LIBRARY}>)
endif()
set_target_properties(isoparam PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME isoparam)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS isoparam EXPORT isoparamTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(_s ${ISOPARAM_STAGES})
  install(DIRECTORY ${_s}/include/isoparam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(FILES include/isoparam/isoparam.hpp ${CMAKE_CURRENT_BINARY_DIR}/include/isoparam/config.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/isoparam)
install(EXPORT isoparamTargets NAMESPACE isoparam:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/isoparam)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/isoparamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/isoparamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/isoparam)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/isoparamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/isoparamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/isoparamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/isoparam)
