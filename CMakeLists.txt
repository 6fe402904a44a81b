cmake_minimum_required(VERSION 3.18)
project(ermorph VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
option(ERM_WERROR "Treat warnings as errors" OFF)

include(GNUInstallDirs)
# the installed ermorph finds PETSc/SLEPc where it was linked against them (outside the default path)
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH TRUE)
include(CMakePackageConfigHelpers)
find_package(MPI REQUIRED COMPONENTS C)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc>=3.18)
pkg_check_modules(SLEPC REQUIRED IMPORTED_TARGET SLEPc>=3.18)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
# petscviewerhdf5.h includes hdf5.h, whose folder PETSc.pc does not list
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-openmpi)
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)
file(STRINGS ${METIS_INCLUDE_DIR}/metis.h _metis_ver REGEX "#define METIS_VER_(MAJOR|MINOR)")
if(NOT _metis_ver MATCHES "MAJOR +5")
  message(FATAL_ERROR "METIS 5.x is required (found: ${_metis_ver})")
endif()

# ASan + UBSan for the whole suite (.ci/run's second configuration); reports are fatal there
# through ASAN_OPTIONS / UBSAN_OPTIONS halt_on_error=1
option(ERM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(ERM_SANITIZE_FLAGS "")
if(ERM_SANITIZE)
  set(ERM_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${ERM_SANITIZE_FLAGS})
  add_link_options(${ERM_SANITIZE_FLAGS})
endif()

set(ERM_WARNINGS -Wall -Wextra)
if(ERM_WERROR)
  list(APPEND ERM_WARNINGS -Werror)
endif()

# One source file per term, phase, format: new files join the library without editing this list.
file(GLOB_RECURSE ERM_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.c)
list(FILTER ERM_LIB_SOURCES EXCLUDE REGEX "/src/app/")
add_library(ermorph ${ERM_LIB_SOURCES})
set_target_properties(ermorph PROPERTIES OUTPUT_NAME ermorph)
target_include_directories(ermorph PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> PRIVATE ${METIS_INCLUDE_DIR})
target_compile_options(ermorph PRIVATE ${ERM_WARNINGS} -fno-math-errno) # sqrt without the errno branch, so face loops vectorise; nothing reads errno after a math call
target_compile_definitions(ermorph PRIVATE ERM_VERSION="${PROJECT_VERSION}")
target_link_options(ermorph INTERFACE ${ERM_SANITIZE_FLAGS}) # programs built against a sanitized libermorph
target_link_libraries(ermorph PUBLIC PkgConfig::SLEPC PkgConfig::PETSC MPI::MPI_C PkgConfig::CJSON PkgConfig::HDF5 ${METIS_LIBRARY} m)

add_executable(ermorph_app src/app/ermorph.c)
set_target_properties(ermorph_app PROPERTIES OUTPUT_NAME ermorph)
target_compile_options(ermorph_app PRIVATE ${ERM_WARNINGS})
target_link_libraries(ermorph_app PRIVATE ermorph)

# cmake --install: bin/ermorph, the public header, libermorph, ermorph.pc (pkg-config) and a CMake
# package config (find_package(ermorph) gives ermorph::ermorph). The private headers stay in the tree.
install(TARGETS ermorph_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ermorph EXPORT ermorphTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${CMAKE_SOURCE_DIR}/include/ermorph.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# relocatable: the prefix is found from the .pc file's own place, so --prefix at install time works
file(RELATIVE_PATH ERM_PC_TO_PREFIX ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
string(REGEX REPLACE "/$" "" ERM_PC_TO_PREFIX "${ERM_PC_TO_PREFIX}")
get_filename_component(METIS_LIBDIR ${METIS_LIBRARY} DIRECTORY)
string(REPLACE ";" " " ERM_PC_SANITIZE "${ERM_SANITIZE_FLAGS}")
configure_file(${CMAKE_SOURCE_DIR}/cmake/ermorph.pc.in ${CMAKE_BINARY_DIR}/ermorph.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/ermorph.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
set(ERM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ermorph)
install(EXPORT ermorphTargets NAMESPACE ermorph:: DESTINATION ${ERM_CMAKE_DIR})
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/ermorphConfig.cmake.in ${CMAKE_BINARY_DIR}/ermorphConfig.cmake INSTALL_DESTINATION ${ERM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/ermorphConfigVersion.cmake VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/ermorphConfig.cmake ${CMAKE_BINARY_DIR}/ermorphConfigVersion.cmake DESTINATION ${ERM_CMAKE_DIR})

enable_testing()
add_subdirectory(tests)
