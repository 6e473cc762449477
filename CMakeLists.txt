cmake_minimum_required(VERSION 3.20)
project(pdfatigue VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PDF_NATIVE "Compile with -march=native (not portable)" OFF)
option(PDF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PDF_PERF_FACTORISATIONS "Build perf/factorisations.cpp (needs UMFPACK, MUMPS, METIS; perf/factorisations.sh)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nanoflann REQUIRED)
find_package(VTK REQUIRED COMPONENTS IOXML CommonCore CommonDataModel)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(doctest REQUIRED)

add_compile_options(-Wall -Wextra)
# Warnings are errors in the Makefile's builds (`make run`, `make test`, so CI): the code is
# warning-free under these flags with Debian 12's g++.
option(PDF_WERROR "treat compiler warnings as errors" OFF)
if(PDF_WERROR)
  add_compile_options(-Werror)
endif()
# No fused multiply-adds anywhere (GCC's default in ISO mode, Clang's is on): every product and
# sum rounds on its own, so vectorised and scalar paths, and the AVX2 and SSE2 clones, agree to
# the bit.
add_compile_options(-ffp-contract=off)
if(PDF_NATIVE)
  add_compile_options(-march=native)
endif()
if(PDF_SANITIZE)
  # UBSan errors abort (so ctest fails); libstdc++ assertions catch e.g. an empty optional.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -D_GLIBCXX_ASSERTIONS)
  add_link_options(-fsanitize=address,undefined)
endif()

configure_file(include/pdfatigue/version.hpp.in ${CMAKE_BINARY_DIR}/generated/pdfatigue/version.hpp)

add_library(pdfcore
  src/model/config.cpp
  src/model/config_schema.cpp
  src/model/discretization.cpp
  src/model/bonds.cpp
  src/model/model.cpp
  src/model/kernel.cpp
  src/solve/solver.cpp
  src/solve/solver_tangent.cpp
  src/solve/chord_patch.cpp
  src/solve/auto_cost.cpp
  src/solve/solver_state.cpp
  src/solve/band_lu.cpp
  src/solve/tangent.cpp
  src/io/vtu_writer.cpp
  src/io/vtk_smp.cpp
  src/io/summary.cpp
  src/cli/run.cpp
  src/cli/commands.cpp
  src/fatigue/calibration.cpp
  src/fatigue/side_by_side.cpp
  src/fatigue/fatigue_fit.cpp
  src/fatigue/threshold_fit.cpp
  src/fatigue/fit_input.cpp
  src/fatigue/power_law_fit.cpp
  src/fatigue/fatigue.cpp
  src/fatigue/fatigue_results.cpp
  src/fatigue/fatigue_state.cpp
  src/fatigue/run_files.cpp
  src/fatigue/separation.cpp
  src/fatigue/crack_paths.cpp
  src/fatigue/ramp.cpp
  src/io/checkpoint.cpp
  src/cli/bench.cpp)
target_include_directories(pdfcore PUBLIC include ${CMAKE_BINARY_DIR}/generated PRIVATE src)
# VTK 9.1's vtkSMPTools.h (Debian 12's) is not valid C++20: the one file that includes it is C++17
# (src/io/vtk_smp.cpp; it shares no types with the rest).
set_source_files_properties(src/io/vtk_smp.cpp PROPERTIES COMPILE_OPTIONS "-std=c++17;-Wno-deprecated-declarations")
# The kernel's material loop (src/model/kernel.cpp, material_batch) vectorises only if the compiler may
# evaluate its divisions unconditionally; no floating-point trap is enabled, and the results are
# the same bits (it permits no reassociation; contraction is off above).
set_source_files_properties(src/model/kernel.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
# Eigen's OpenMP-parallel dense products split their sums by thread count; results must not.
target_compile_definitions(pdfcore PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(pdfcore
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE nanoflann::nanoflann tomlplusplus::tomlplusplus
          VTK::IOXML VTK::CommonCore VTK::CommonDataModel)
vtk_module_autoinit(TARGETS pdfcore MODULES VTK::IOXML VTK::CommonCore VTK::CommonDataModel)

add_executable(pdfatigue src/cli/main.cpp)
target_link_libraries(pdfatigue PRIVATE pdfcore CLI11::CLI11)

enable_testing()
add_executable(pdftests
  tests/main.cpp
  tests/test_material.cpp
  tests/test_bonds.cpp
  tests/test_kernel.cpp
  tests/test_config.cpp
  tests/test_sheet.cpp
  tests/test_calibration.cpp
  tests/test_fatigue.cpp
  tests/test_life.cpp
  tests/test_toughness.cpp
  tests/test_fatigue_fit.cpp
  tests/test_properties.cpp
  tests/test_stability.cpp
  tests/test_tangent.cpp
  tests/test_band_auto.cpp
  tests/test_scenes.cpp
  tests/test_checkpoint.cpp)
target_link_libraries(pdftests PRIVATE pdfcore doctest::doctest VTK::IOXML VTK::CommonCore VTK::CommonDataModel)
# The solvers' private rules (src/solve/solver_detail.hpp) are tested on their own as well.
target_include_directories(pdftests PRIVATE src)
vtk_module_autoinit(TARGETS pdftests MODULES VTK::IOXML VTK::CommonCore VTK::CommonDataModel)
target_compile_definitions(pdftests PRIVATE PDF_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_test(NAME pdftests COMMAND pdftests)
add_test(NAME cli_smoke COMMAND ${CMAKE_SOURCE_DIR}/tests/cli_smoke.sh $<TARGET_FILE:pdfatigue> ${CMAKE_SOURCE_DIR})
add_test(NAME layers COMMAND ${CMAKE_SOURCE_DIR}/tests/check_layers.sh ${CMAKE_SOURCE_DIR})
add_test(NAME cli_calibrate COMMAND ${CMAKE_SOURCE_DIR}/tests/cli_calibrate.sh $<TARGET_FILE:pdfatigue> ${CMAKE_SOURCE_DIR})
add_test(NAME faults COMMAND ${CMAKE_SOURCE_DIR}/tests/faults.sh $<TARGET_FILE:pdfatigue> ${CMAKE_SOURCE_DIR})
add_test(NAME docs COMMAND ${CMAKE_SOURCE_DIR}/tests/check_docs.sh ${CMAKE_SOURCE_DIR})

# A benchmark only (perf/factorisations.sh): the solver links none of these libraries.
if(PDF_PERF_FACTORISATIONS)
  find_library(UMFPACK_LIB umfpack REQUIRED)
  find_library(SMUMPS_LIB smumps_seq REQUIRED)
  find_library(MUMPS_COMMON_LIB mumps_common_seq REQUIRED)
  find_library(MPISEQ_LIB mpiseq_seq REQUIRED)
  find_library(PORD_LIB pord_seq REQUIRED)
  find_library(METIS_LIB metis REQUIRED)
  find_path(MUMPS_SEQ_MPI_H mpi.h PATHS /usr/include/mumps_seq NO_DEFAULT_PATH REQUIRED)
  add_executable(pdf_factorisations perf/factorisations.cpp)
  target_include_directories(pdf_factorisations PRIVATE src ${MUMPS_SEQ_MPI_H})
  target_link_libraries(pdf_factorisations PRIVATE pdfcore ${UMFPACK_LIB} ${SMUMPS_LIB} ${MUMPS_COMMON_LIB}
                        ${MPISEQ_LIB} ${PORD_LIB} ${METIS_LIB})
endif()
