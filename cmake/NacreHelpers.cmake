# Helpers shared by every folder: warnings, the instruction set, sanitizers, and one-line declarations
# of tests, fuzz targets and benchmarks.

# The repository root, also when Nacre is built as a subproject.
get_filename_component(NACRE_ROOT_DIR "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)

# nacre_set_warnings(target): the project's warning set, errors when NACRE_WERROR.
function(nacre_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                         -Wconversion-null -Wno-unused-parameter)
  if(NACRE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

if(NACRE_ARCH)
  add_compile_options(-march=${NACRE_ARCH})
endif()

if(NACRE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# nacre_add_library(name SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# A static library whose public headers live beside its sources and are included as
# "<folder>/<header>.h" from the repository root's folder (e.g. "model/optics/fresnel.h").
function(nacre_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  add_library(nacre::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC ${NACRE_ROOT_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  nacre_set_warnings(${name})
endfunction()

# nacre_add_test(name SOURCES ... LIBS ... [LABELS ...] [TIMEOUT s] [ENV ...] [SHARDS n])
# One GoogleTest executable per call, run from the source data folder's parent so tests can read data/.
# It is one CTest entry, or with SHARDS n > 1 the n shards of GoogleTest's own sharding (GTEST_TOTAL_SHARDS,
# GTEST_SHARD_INDEX), name_shard0 ... name_shard<n-1>, which `ctest -j` runs side by side. One entry per
# program rather than per case (gtest_discover_tests): a program's cases share what it builds once (models,
# traced scenes), which one process per case would build again for each of the ~450 cases; the slow programs
# are sharded instead.
function(nacre_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;SHARDS" "SOURCES;LIBS;LABELS;ENV" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE NACRE_DATA_DIR="${NACRE_SOURCE_DATA_DIR}")
  nacre_set_warnings(${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  if(ARG_SHARDS AND ARG_SHARDS GREATER 1)
    math(EXPR last "${ARG_SHARDS} - 1")
    foreach(i RANGE ${last})
      set(env ${ARG_ENV})
      list(APPEND env GTEST_TOTAL_SHARDS=${ARG_SHARDS} GTEST_SHARD_INDEX=${i})
      add_test(NAME ${name}_shard${i} COMMAND ${name} --gtest_brief=1)
      set_tests_properties(${name}_shard${i} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}"
                           ENVIRONMENT "${env}")
    endforeach()
  else()
    add_test(NAME ${name} COMMAND ${name} --gtest_brief=1)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}"
                         ENVIRONMENT "${ARG_ENV}")
  endif()
  get_property(deferred DIRECTORY PROPERTY NACRE_TEST_KINDS_DEFERRED)
  if(NOT deferred)
    set_property(DIRECTORY PROPERTY NACRE_TEST_KINDS_DEFERRED ON)
    cmake_language(DEFER CALL nacre_label_tests)
  endif()
endfunction()

# Every test's kind, beside its part's label: unit (GoogleTest in one process), cli (runs the built `nacre`,
# or a browser against it), devices (the transports and drivers against the simulated rig, umockdev
# included), docs, fuzz (the fuzzers label themselves); and slow, over 30 s in the Release pass. So
# `ctest -L unit -LE slow` is the quick loop and `ctest -L cli` the command line's. nacre_add_test defers
# this to the end of its folder (CMake 3.25 sets a test's properties only there); a folder of scripts
# alone calls it last.
set(NACRE_SLOW_TESTS full_fast_agreement_test protocol_model_spin_check nacre_cli_test glints_test
    scan_soak_cli_test dashboard_scan_test)
function(nacre_label_tests)
  get_property(names DIRECTORY PROPERTY TESTS)
  foreach(test ${names})
    set(t ${test})
    string(REGEX REPLACE "_shard[0-9]+$" "" t "${t}")  # a shard is labelled as its program
    get_test_property(${test} LABELS labels)
    if(labels MATCHES "fuzz")
      set(kind "")
    elseif(labels MATCHES "cli" OR t MATCHES "_cli_test$|^paint_cli_|_browser_test$|^dashboard_scan_test$|^command_reference_in_step$|^nacre_version$")
      set(kind cli)
    elseif(t MATCHES "^transports_test$|^drivers_")
      set(kind devices)
    elseif(t MATCHES "^docs_")
      set(kind docs)
    else()
      set(kind unit)
    endif()
    if(kind)
      set_property(TEST ${test} APPEND PROPERTY LABELS ${kind})
    endif()
    if(t IN_LIST NACRE_SLOW_TESTS)
      set_property(TEST ${test} APPEND PROPERTY LABELS slow)
    endif()
  endforeach()
endfunction()

# nacre_add_fuzzer(name SOURCES ... LIBS ... [SECONDS n] [CORPUS dir])
# A libFuzzer target, built only with NACRE_FUZZ (clang). CTest runs it for SECONDS (default 5);
# scripts/fuzz runs it for as long as asked.
function(nacre_add_fuzzer name)
  cmake_parse_arguments(ARG "" "SECONDS;CORPUS" "SOURCES;LIBS" ${ARGN})
  if(NOT NACRE_FUZZ)
    return()
  endif()
  if(NOT ARG_SECONDS)
    set(ARG_SECONDS 5)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(corpus_args)
  if(ARG_CORPUS)
    set(corpus_args ${ARG_CORPUS})
  endif()
  add_test(NAME ${name}
           COMMAND ${name} -max_total_time=${ARG_SECONDS} -print_final_stats=1 ${corpus_args})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 120)
endfunction()

# nacre_add_bench(name SOURCES ... LIBS ...): a benchmark program (not run by CTest).
function(nacre_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  if(NOT NACRE_BUILD_BENCHMARKS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE NACRE_DATA_DIR="${NACRE_SOURCE_DATA_DIR}")
  nacre_set_warnings(${name})
endfunction()

# nacre_embed_text(target var_name file): compiles FILE's text into TARGET as
# `extern const char* const var_name` (namespace nacre::embedded), so the tool needs no data folder at run time.
function(nacre_embed_text target var_name file)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/embedded_${var_name}.cpp)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DIN=${file} -DOUT=${out} -DVAR=${var_name} -P ${NACRE_ROOT_DIR}/cmake/EmbedText.cmake
    DEPENDS ${file} ${NACRE_ROOT_DIR}/cmake/EmbedText.cmake
    COMMENT "Embedding ${file}")
  target_sources(${target} PRIVATE ${out})
endfunction()
