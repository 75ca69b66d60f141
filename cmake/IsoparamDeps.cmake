# All dependencies come from Debian's packages (tools/install-deps.sh).
find_package(Threads REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(Eigen3 3.3 NO_MODULE REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)
# The pictures (ISOPARAM_BUILD_VIZ) draw through Cairo (libcairo2-dev): raster, SVG and PDF
# surfaces. Nothing else needs it.
if(ISOPARAM_BUILD_VIZ)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
endif()
find_package(nlohmann_json 3 CONFIG REQUIRED)
# libfmt (libfmt-dev), header-only: Dragonbox's shortest digits for the OBJ and PLY text
# writers (lib/mesh/number_text.cpp). Nothing is linked, and an installed isoparam needs none.
find_package(fmt CONFIG REQUIRED)
# Debian's NIFTIConfig.cmake points at /usr/lib/libznz.so.* which the package does not
# ship (it is under the multiarch dir), so find nifticlib by hand.
find_path(NIFTI_INCLUDE_DIR nifti1_io.h PATH_SUFFIXES nifti REQUIRED)
find_library(NIFTI_IO_LIBRARY niftiio REQUIRED)
find_library(NIFTI_ZNZ_LIBRARY znz REQUIRED)
if(NOT TARGET isoparam_nifti)
  add_library(isoparam_nifti INTERFACE)
  target_include_directories(isoparam_nifti SYSTEM INTERFACE ${NIFTI_INCLUDE_DIR})
  target_link_libraries(isoparam_nifti INTERFACE ${NIFTI_IO_LIBRARY} ${NIFTI_ZNZ_LIBRARY} ZLIB::ZLIB m)
endif()
# Debian ships OpenVDB's find module, not a config file.
if(EXISTS /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
  list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
endif()
file(GLOB _ovdb_dirs /usr/lib/*/cmake/OpenVDB)
list(APPEND CMAKE_MODULE_PATH ${_ovdb_dirs})
# FindOpenVDB sets BUILD_SHARED_LIBS ON as a side effect; keep the project's own choice.
set(_isoparam_shared ${BUILD_SHARED_LIBS})
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
set(BUILD_SHARED_LIBS ${_isoparam_shared})
