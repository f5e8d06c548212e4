# Fuzz targets for the three scene loaders (README.md in this folder). The same target sources
# build two ways:
#  - with PHONGREF_BUILD_TESTS (the normal build, any compiler): <target>_replay, each target
#    linked with replay_main.cpp, and the ctest tests fuzz_replay_<target> that run it on
#    corpus/<target> and regressions/<target> (the crash-regression tests); and, when a clang++
#    is installed, the test fuzz_run (label `fuzz`), a short real fuzz run (run_fuzzers.sh);
#  - with PHONGREF_FUZZ (Clang only; run_fuzzers.sh configures it in its own build folder):
#    the libFuzzer executables fuzz_<target>.
set(phongref_fuzz_targets scene_json gltf obj command)
# `command` (a whole command: load, tessellate, both exports) also needs the exporters.
set(phongref_fuzz_libs_command phongref_exporters)

if(PHONGREF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PHONGREF_FUZZ needs Clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage instrumentation and sanitizers for the loaders themselves, not only the targets:
  # libFuzzer is guided by the coverage of the code under test. Every UBSan report aborts, so
  # that libFuzzer stops and keeps the input.
  set(phongref_fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  foreach(layer base math image scene)
    target_compile_options(phongref_${layer} PRIVATE ${phongref_fuzz_flags})
  endforeach()
  target_compile_options(phongref_exporters PRIVATE ${phongref_fuzz_flags})
  add_library(phongref_fuzz_support STATIC fuzz_support.cpp)
  target_compile_options(phongref_fuzz_support PRIVATE ${phongref_fuzz_flags})
  target_link_libraries(phongref_fuzz_support PUBLIC phongref_scene)
  foreach(t ${phongref_fuzz_targets})
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_compile_options(fuzz_${t} PRIVATE ${phongref_fuzz_flags})
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(fuzz_${t} PRIVATE phongref_fuzz_support ${phongref_fuzz_libs_${t}})
  endforeach()
endif()

if(PHONGREF_BUILD_TESTS)
  add_library(phongref_fuzz_replay_support STATIC fuzz_support.cpp)
  target_link_libraries(phongref_fuzz_replay_support PUBLIC phongref_scene)
  foreach(t ${phongref_fuzz_targets})
    add_executable(fuzz_${t}_replay fuzz_${t}.cpp replay_main.cpp)
    target_link_libraries(fuzz_${t}_replay PRIVATE phongref_fuzz_replay_support ${phongref_fuzz_libs_${t}})
    add_test(NAME fuzz_replay_${t}
             COMMAND fuzz_${t}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(fuzz_replay_${t} PROPERTIES TIMEOUT 300)
  endforeach()

  # The short fuzz run needs Clang with libFuzzer; without one there is nothing to run.
  find_program(PHONGREF_FUZZ_CXX NAMES clang++-14 clang++ DOC "Clang for the libFuzzer build of the fuzz_run test")
  if(PHONGREF_FUZZ_CXX)
    add_test(NAME fuzz_run
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzers.sh
                     --source ${PROJECT_SOURCE_DIR} --build ${CMAKE_BINARY_DIR}/fuzz-clang
                     --cxx ${PHONGREF_FUZZ_CXX} --seconds 20)
    # RUN_SERIAL: it uses both cores for its build, then one per fuzzer in turn. 900 s covers a
    # first build of the fuzzers on two cores; a preset with a longer test timeout (the
    # sanitiser preset, whose fresh build folder shares no objects) gives it that one.
    set(phongref_fuzz_timeout 900)
    if(PHONGREF_TEST_TIMEOUT GREATER phongref_fuzz_timeout)
      set(phongref_fuzz_timeout ${PHONGREF_TEST_TIMEOUT})
    endif()
    set_tests_properties(fuzz_run PROPERTIES LABELS fuzz TIMEOUT ${phongref_fuzz_timeout} RUN_SERIAL TRUE)
  else()
    message(STATUS "No clang++ found: the fuzz_run test (label fuzz) is not defined")
  endif()
endif()
