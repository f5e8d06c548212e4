cmake_minimum_required(VERSION 3.25)
project(phongref VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# The renderer is built and run on the same machine (README's commands), so it may use every
# instruction the machine has; switch off for a portable binary.
option(PHONGREF_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(PHONGREF_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PHONGREF_BUILD_BENCH "Build the Google Benchmark programs" ON)
# The aarch64 cross build (cmake/aarch64-linux-gnu.cmake) has Debian's arm64 libraries for the
# renderer, the exporters and the tests, but not OpenImageIO or EGL/OpenGL: it leaves out the
# image-reading module (read_image then fails with its "cannot load" error) and the llvmpipe tools.
option(PHONGREF_CROSS_SUBSET "Leave out the OpenImageIO reader module and the llvmpipe tools" OFF)

add_compile_options(-Wall -Wextra)
# Only where the compiler can tell the machine's CPU: not when cross-compiling (the build machine
# is not the target), nor with a compiler that lacks the flag.
if(PHONGREF_NATIVE AND NOT CMAKE_CROSSCOMPILING)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native PHONGREF_HAS_MARCH_NATIVE)
  if(PHONGREF_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
  endif()
endif()
# No errno from sqrt and no trapping floating-point exceptions let GCC if-convert and vectorise
# the shading loops (a guarded 1/d is otherwise kept as a branch). Rounding, NaN and Inf
# semantics are unchanged: this is not -ffast-math. -fopenmp-simd honours `#pragma omp simd`
# (no OpenMP runtime) on the loops still left to the auto-vectoriser (the vertex stage's); the
# per-pixel loops are written on vector types (src/shading/simd.h).
add_compile_options(-fno-math-errno -fno-trapping-math -fopenmp-simd)

find_package(PkgConfig REQUIRED)
# Debian's OpenImageIO CMake config names /usr/include/opencv4 and breaks generation;
# pkg-config is the working route.
if(NOT PHONGREF_CROSS_SUBSET)
  pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
endif()
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# One static library per layer (docs/architecture.md, "Layers"), each linking only the layers of
# lower rows that it includes; tests/layering_test.cpp holds every #include to the same order.
# A layer of headers only (shading, render_api) is an INTERFACE library until it has sources.
function(phongref_layer name)
  cmake_parse_arguments(PARSE_ARGV 1 L "" "" "SOURCES;LINK")
  if(L_SOURCES)
    add_library(phongref_${name} STATIC ${L_SOURCES})
    target_include_directories(phongref_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(phongref_${name} PUBLIC ${L_LINK})
  else()
    add_library(phongref_${name} INTERFACE)
    target_include_directories(phongref_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(phongref_${name} INTERFACE ${L_LINK})
  endif()
endfunction()

# Row 0. base: errors, file reading and writing, number formatting, memory, threads.
file(GLOB base_sources CONFIGURE_DEPENDS src/base/*.cpp)
phongref_layer(base SOURCES ${base_sources} LINK Threads::Threads)

# Row 1. math: vectors and matrices. image: images, written with libpng and OpenEXR and read by
# OpenImageIO from a module loaded on first use, so that a process that only writes never loads
# its ~260 libraries (~0.45 s here).
file(GLOB math_sources CONFIGURE_DEPENDS src/math/*.cpp)
phongref_layer(math SOURCES ${math_sources})
if(NOT PHONGREF_CROSS_SUBSET)
  add_library(phongref_oiio MODULE src/image/oiio/oiio_read.cpp)
  target_include_directories(phongref_oiio PRIVATE src)
  target_link_libraries(phongref_oiio PRIVATE PkgConfig::OIIO)
  set(phongref_oiio_module "$<TARGET_FILE:phongref_oiio>")
else()
  set(phongref_oiio_module "${CMAKE_CURRENT_BINARY_DIR}/libphongref_oiio.so")  # never built
endif()
file(GLOB image_sources CONFIGURE_DEPENDS src/image/*.cpp)
phongref_layer(image SOURCES ${image_sources} LINK phongref_base)
target_link_libraries(phongref_image PRIVATE PkgConfig::OPENEXR PNG::PNG ${CMAKE_DL_LIBS})
target_compile_definitions(phongref_image PRIVATE PHONGREF_OIIO_MODULE="${phongref_oiio_module}")
if(TARGET phongref_oiio)
  add_dependencies(phongref_image phongref_oiio)
endif()

# Row 2. scene: the scene model and its loaders and writer, what every later part shares.
# compare: image metrics and the falloff and highlight checks (images only, never a renderer).
file(GLOB scene_sources CONFIGURE_DEPENDS src/scene/*.cpp)
phongref_layer(scene SOURCES ${scene_sources} LINK phongref_math phongref_base nlohmann_json::nlohmann_json tinyobjloader::tinyobjloader)
# tinygltf (header-only, implementation in src/scene/tinygltf_impl.cpp): phongref decodes and
# encodes no images, so stb_image stays out of every file that includes it.
target_compile_definitions(phongref_scene PUBLIC TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE
  PHONGREF_SCHEMA_PATH="${CMAKE_CURRENT_SOURCE_DIR}/docs/scene.schema.json")
file(GLOB compare_sources CONFIGURE_DEPENDS src/compare/*.cpp)
phongref_layer(compare SOURCES ${compare_sources} LINK phongref_image)

# Row 3. shading: the model's formulas. render_api: the renderers' options, passes and results
# (its mistakes.h names are defined by the rasteriser, raster/mistakes.cpp). runreport: run
# documents and their pages.
file(GLOB shading_sources CONFIGURE_DEPENDS src/shading/*.cpp)
phongref_layer(shading SOURCES ${shading_sources} LINK phongref_scene)
file(GLOB render_api_sources CONFIGURE_DEPENDS src/render_api/*.cpp)
phongref_layer(render_api SOURCES ${render_api_sources} LINK phongref_scene phongref_image)
file(GLOB runreport_sources CONFIGURE_DEPENDS src/runreport/*.cpp)
phongref_layer(runreport SOURCES ${runreport_sources} LINK phongref_scene)

# Row 4. The system of record (the rasteriser, the analytic reference) and the exporters, which
# read only the scene model and the model's formulas.
file(GLOB raster_sources CONFIGURE_DEPENDS src/raster/*.cpp)
phongref_layer(raster SOURCES ${raster_sources} LINK phongref_render_api phongref_shading)
file(GLOB analytic_sources CONFIGURE_DEPENDS src/analytic/*.cpp)
phongref_layer(analytic SOURCES ${analytic_sources} LINK phongref_render_api phongref_shading)
file(GLOB exporter_sources CONFIGURE_DEPENDS exporters/*/*.cpp)
phongref_layer(exporters SOURCES ${exporter_sources} LINK phongref_shading)
target_include_directories(phongref_exporters PUBLIC exporters)

# Row 5. masks: what two correct renderers can be expected to agree on, and the checkability
# rule built on them, shared by the scene generator (which must draw only scenes the comparison
# can check), the cross-validation and the grader.
file(GLOB masks_sources CONFIGURE_DEPENDS src/masks/*.cpp)
phongref_layer(masks SOURCES ${masks_sources} LINK phongref_raster phongref_compare)

# Row 6. Seeded random scenes and scene mutations for the cross-validation. The generator
# redraws a scene until the checkability rule holds (masks, which renders it).
# -ffp-contract=off: no a * b + c fused into an FMA on one machine and not on another, so the
# drawn scene text is the same everywhere (src/scenegen/random_scene.cpp).
file(GLOB scenegen_sources CONFIGURE_DEPENDS src/scenegen/*.cpp)
phongref_layer(scenegen SOURCES ${scenegen_sources} LINK phongref_masks)
target_compile_options(phongref_scenegen PRIVATE -ffp-contract=off)

# Row 7. The cross-validation (external runners and the core that drives renderers, exporters
# and comparison; the run API writes the run's document) and the coursework grader.
file(GLOB crossval_sources CONFIGURE_DEPENDS src/crossval/*.cpp)
phongref_layer(crossval SOURCES ${crossval_sources}
  LINK phongref_analytic phongref_exporters phongref_scenegen phongref_runreport)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
file(GLOB grade_sources CONFIGURE_DEPENDS src/grade/*.cpp)
phongref_layer(grade SOURCES ${grade_sources} LINK phongref_masks phongref_runreport)
target_link_libraries(phongref_grade PRIVATE PkgConfig::TOMLPP)

# Row 8. The work-precision study (docs/study.md): sweeps each renderer's cost knob against the
# analytic reference; drives the renderer, the exporters and the external runners, as crossval does.
file(GLOB study_sources CONFIGURE_DEPENDS src/study/*.cpp)
phongref_layer(study SOURCES ${study_sources} LINK phongref_crossval)

# Row 8. One student's shaders run contained (docs/shader-assignments.md): the reference compiler
# and phongref-gl as children with resource limits, through crossval's subprocess runner.
file(GLOB shader_run_sources CONFIGURE_DEPENDS src/shader_run/*.cpp)
phongref_layer(shader_run SOURCES ${shader_run_sources} LINK phongref_crossval)

# Row 9. A class that hands in shaders: drawn contained, staged as images, graded by the grader.
file(GLOB shader_grade_sources CONFIGURE_DEPENDS src/shader_grade/*.cpp)
phongref_layer(shader_grade SOURCES ${shader_grade_sources} LINK phongref_shader_run phongref_grade phongref_exporters)

# Row 10. The command line.
file(GLOB cli_sources CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(phongref ${cli_sources})
target_link_libraries(phongref PRIVATE phongref_study phongref_grade phongref_shader_grade CLI11::CLI11)
target_compile_definitions(phongref PRIVATE PHONGREF_VERSION="${PROJECT_VERSION}")
# `crossval --random` draws meshes from the repository's reference meshes unless --meshes says otherwise.
target_compile_definitions(phongref PRIVATE PHONGREF_MESH_DIR="${CMAKE_CURRENT_SOURCE_DIR}/reference_scenes/meshes")

# phongref-gl (docs/opengl.md, "## phongref-gl"): renders an exported GLSL folder headless through
# EGL. A second executable, next to phongref, so that phongref itself links no OpenGL (its
# start-up time). Not in the aarch64 cross subset, which has no EGL/OpenGL libraries.
if(NOT PHONGREF_CROSS_SUBSET)
  pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
  pkg_check_modules(OPENGL REQUIRED IMPORTED_TARGET opengl)
  file(GLOB gl_host_sources CONFIGURE_DEPENDS src/gl_host/*.cpp)
  add_executable(phongref-gl ${gl_host_sources})
  target_include_directories(phongref-gl PRIVATE src)
  target_link_libraries(phongref-gl PRIVATE phongref_image phongref_scene phongref_base nlohmann_json::nlohmann_json
    PkgConfig::EGL PkgConfig::OPENGL)
endif()

if(PHONGREF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB test_sources CONFIGURE_DEPENDS tests/*_test.cpp)
  # Seconds a test may take. The sanitiser preset raises it: ASan runs phongref 2-5x slower, and
  # the signal sweeps (34 runs each) then take longer than 600 s on a loaded 2-core machine.
  set(PHONGREF_TEST_TIMEOUT 600 CACHE STRING "ctest timeout per test, in seconds")
  # tests/support.cpp compiled once for every test target (it was once per target: 68 copies).
  add_library(phongref_test_support STATIC tests/support.cpp)
  target_link_libraries(phongref_test_support PUBLIC nlohmann_json::nlohmann_json GTest::gtest)
  target_compile_definitions(phongref_test_support PRIVATE
    PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PHONGREF_CLI="$<TARGET_FILE:phongref>")
  foreach(test_source ${test_sources})
    get_filename_component(test_name ${test_source} NAME_WE)
    add_executable(${test_name} ${test_source})
    target_compile_definitions(${test_name} PRIVATE
      PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
      PHONGREF_CLI="$<TARGET_FILE:phongref>")
    # The portable tests (below) include the layers up to the renderer, the analytic reference and
    # the exporters, and run no CLI: linked to those alone, another compiler's build of them
    # (.ci/run's Clang stage, the aarch64 preset) compiles neither the grader nor the CLI.
    if(test_name MATCHES "^(render|parallel|platform|conformance|stability|tessellate|scene_load|compare)_test$")
      target_link_libraries(${test_name} PRIVATE phongref_test_support phongref_analytic phongref_compare
        phongref_raster phongref_exporters GTest::gtest_main)
    else()
      target_link_libraries(${test_name} PRIVATE phongref_test_support phongref_study phongref_grade GTest::gtest_main)
      add_dependencies(${test_name} phongref)
    endif()
    # Generated scenes against the external renderers carry a label of their own
    # (`ctest -L random`, `ctest -LE random`); they run in the normal suite too.
    set(test_labels "")
    if(test_name STREQUAL "random_crossval_test")
      set(test_labels "random")
    endif()
    # The study's POV-Ray and Cycles sweeps (about 20 s): `ctest -LE study_external` skips them.
    if(test_name STREQUAL "study_external_test")
      set(test_labels "study_external")
    endif()
    # docs/batch.md's Slurm recipes on a one-node cluster the test starts itself (as root): `ctest -L slurm`.
    if(test_name STREQUAL "slurm_recipe_test")
      set(test_labels "slurm")
    endif()
    # The GLSL student renderer on Mesa's llvmpipe (tests/llvmpipe): `ctest -L llvmpipe`.
    if(test_name MATCHES "^llvmpipe_")
      set(test_labels "llvmpipe")
    endif()
    # The renderer, shading and scene tests: no external renderer, no CLI subprocess, no image
    # reading, so they also run under another compiler and, under qemu, another architecture
    # (README.md, "Other compilers and architectures"): `ctest -L portable`.
    if(test_name MATCHES "^(render|parallel|platform|conformance|stability|tessellate|scene_load|compare)_test$")
      set(test_labels "portable")
      list(APPEND portable_test_targets ${test_name})
    endif()
    gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${PHONGREF_TEST_TIMEOUT} LABELS "${test_labels}")
  endforeach()
  # The hidden scenes' kind keys: hidden_scenes only generates scenes, so no GL host.
  target_link_libraries(hidden_kinds_test PRIVATE phongref_shader_grade)
  # tests/glsl_export_test.cpp checks the exported shaders with the Khronos reference compiler
  # (Debian's glslang-tools); without it that test fails, saying so.
  find_program(PHONGREF_GLSLANG_VALIDATOR glslangValidator)
  if(PHONGREF_GLSLANG_VALIDATOR)
    target_compile_definitions(glsl_export_test PRIVATE PHONGREF_GLSLANG_VALIDATOR="${PHONGREF_GLSLANG_VALIDATOR}")
  endif()
  # What `ctest -L portable` runs, built alone: `cmake --build <dir> --target portable_tests`.
  add_custom_target(portable_tests DEPENDS ${portable_test_targets})
endif()

if(PHONGREF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(phongref_bench bench/render_bench.cpp bench/machine.cpp)
  target_link_libraries(phongref_bench PRIVATE phongref_raster benchmark::benchmark)
  target_compile_definitions(phongref_bench PRIVATE PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PHONGREF_CLI="$<TARGET_FILE:phongref>")
  add_dependencies(phongref_bench phongref)
  # Per-frame stage percentiles, for comparing two builds (bench/README.md).
  add_executable(phongref_frame_times bench/frame_times.cpp)
  target_link_libraries(phongref_frame_times PRIVATE phongref_raster)
  add_executable(phongref_crossval_bench bench/crossval_bench.cpp)
  target_link_libraries(phongref_crossval_bench PRIVATE benchmark::benchmark)
  target_compile_definitions(phongref_crossval_bench PRIVATE PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PHONGREF_CLI="$<TARGET_FILE:phongref>")
  add_dependencies(phongref_crossval_bench phongref)
  add_executable(phongref_convert_bench bench/convert_bench.cpp)
  target_link_libraries(phongref_convert_bench PRIVATE phongref_exporters benchmark::benchmark)
  target_compile_definitions(phongref_convert_bench PRIVATE PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PHONGREF_CLI="$<TARGET_FILE:phongref>")
  add_dependencies(phongref_convert_bench phongref)
  add_executable(phongref_load_bench bench/load_bench.cpp)
  target_link_libraries(phongref_load_bench PRIVATE phongref_scene benchmark::benchmark)
  target_compile_definitions(phongref_load_bench PRIVATE PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_executable(phongref_grade_bench bench/grade_bench.cpp)
  target_link_libraries(phongref_grade_bench PRIVATE phongref_raster phongref_scenegen benchmark::benchmark)
  target_compile_definitions(phongref_grade_bench PRIVATE PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PHONGREF_CLI="$<TARGET_FILE:phongref>")
  add_dependencies(phongref_grade_bench phongref)
  # A shader class drawn by phongref-gl (docs/shader-assignments.md, "Speed").
  add_executable(phongref_shader_grade_bench bench/shader_grade_bench.cpp)
  target_link_libraries(phongref_shader_grade_bench PRIVATE phongref_shader_grade benchmark::benchmark)
  target_compile_definitions(phongref_shader_grade_bench PRIVATE PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PHONGREF_CLI="$<TARGET_FILE:phongref>")
  add_dependencies(phongref_shader_grade_bench phongref)
  if(TARGET phongref-gl)
    add_dependencies(phongref_shader_grade_bench phongref-gl)
  endif()
endif()

# Fuzz targets for the scene loaders (tests/fuzz/README.md): their replay tests run in the normal
# build; -DPHONGREF_FUZZ=ON with Clang builds the libFuzzer executables themselves.
option(PHONGREF_FUZZ "Build the libFuzzer targets of tests/fuzz (Clang only)" OFF)
if(PHONGREF_BUILD_TESTS OR PHONGREF_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---------------------------------------------------------------------------------------------
# A "student" renderer on another rasteriser (tests/llvmpipe): phongref's tessellation drawn with
# GLSL on Mesa's llvmpipe through headless EGL, graded by tests/llvmpipe_grade_test.cpp. Test
# tooling only; the phongref executable does not link OpenGL.
if(PHONGREF_BUILD_TESTS AND NOT PHONGREF_CROSS_SUBSET)
  # phongref-gl's own tests run the built executable.
  target_link_libraries(llvmpipe_shader_run_test PRIVATE phongref_shader_run)
  target_link_libraries(llvmpipe_shader_grade_test PRIVATE phongref_shader_grade)
  target_link_libraries(llvmpipe_shader_probe_test PRIVATE phongref_shader_grade)
  if(PHONGREF_GLSLANG_VALIDATOR)
    target_compile_definitions(llvmpipe_shader_run_test PRIVATE PHONGREF_GLSLANG_VALIDATOR="${PHONGREF_GLSLANG_VALIDATOR}")
    target_compile_definitions(llvmpipe_shader_grade_test PRIVATE PHONGREF_GLSLANG_VALIDATOR="${PHONGREF_GLSLANG_VALIDATOR}")
    target_compile_definitions(llvmpipe_shader_probe_test PRIVATE PHONGREF_GLSLANG_VALIDATOR="${PHONGREF_GLSLANG_VALIDATOR}")
    target_compile_definitions(llvmpipe_shader_students_test PRIVATE PHONGREF_GLSLANG_VALIDATOR="${PHONGREF_GLSLANG_VALIDATOR}")
  endif()
  foreach(gl_host_test llvmpipe_gl_host_test llvmpipe_gl_export_test llvmpipe_shader_run_test llvmpipe_shader_grade_test
          llvmpipe_shader_probe_test llvmpipe_shader_students_test llvmpipe_shader_scale_test)
    target_compile_definitions(${gl_host_test} PRIVATE PHONGREF_GL_HOST="$<TARGET_FILE:phongref-gl>")
    add_dependencies(${gl_host_test} phongref-gl)
  endforeach()
  add_executable(glsl_render tests/llvmpipe/glsl_render.cpp)
  target_link_libraries(glsl_render PRIVATE phongref_scene phongref_image PkgConfig::EGL PkgConfig::OPENGL)
  target_compile_definitions(llvmpipe_grade_test PRIVATE PHONGREF_GLSL_RENDER="$<TARGET_FILE:glsl_render>")
  add_dependencies(llvmpipe_grade_test glsl_render)
  # The rates on an independent class (docs/grading.md, "Rates on an independent class"):
  # glsl_rates writes the table, llvmpipe_rates_test holds the goals on a few scenes.
  # `glsl_rates --shaders` hands the shader class of tests/llvmpipe/shader_students.h in instead.
  add_library(glsl_rates_lib STATIC tests/llvmpipe/rates.cpp tests/llvmpipe/shader_students.cpp)
  target_link_libraries(glsl_rates_lib PUBLIC phongref_grade phongref_scenegen phongref_shader_grade)
  add_executable(glsl_rates tests/llvmpipe/rates_main.cpp)
  target_link_libraries(glsl_rates PRIVATE glsl_rates_lib)
  target_compile_definitions(glsl_rates PRIVATE PHONGREF_GLSL_RENDER="$<TARGET_FILE:glsl_render>"
    PHONGREF_GL_HOST="$<TARGET_FILE:phongref-gl>" PHONGREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  if(PHONGREF_GLSLANG_VALIDATOR)
    target_compile_definitions(glsl_rates PRIVATE PHONGREF_GLSLANG_VALIDATOR="${PHONGREF_GLSLANG_VALIDATOR}")
  endif()
  add_dependencies(glsl_rates glsl_render phongref-gl)
  target_link_libraries(llvmpipe_rates_test PRIVATE glsl_rates_lib)
  # The shader class of tests/llvmpipe/shader_students.h handed in (a few of its students).
  target_link_libraries(llvmpipe_shader_students_test PRIVATE glsl_rates_lib)
  target_compile_definitions(llvmpipe_rates_test PRIVATE PHONGREF_GLSL_RENDER="$<TARGET_FILE:glsl_render>")
  add_dependencies(llvmpipe_rates_test glsl_render)
endif()
