# Tests that keep the documentation in step with the code and with itself.

# docs/commands/reference.md must be the tool's own --help-all output (scripts/update-command-reference).
add_test(NAME command_reference_in_step
         COMMAND ${CMAKE_SOURCE_DIR}/scripts/update-command-reference --check $<TARGET_FILE:nacre>)

# Every relative link in the Markdown files resolves, and every page is listed in its index.
add_test(NAME docs_links COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py ${CMAKE_SOURCE_DIR})

# `nacre --version` names the version and the instruction set the build targets (scripts/build).
add_test(NAME nacre_version COMMAND $<TARGET_FILE:nacre> --version)
set_tests_properties(nacre_version PROPERTIES
                     PASS_REGULAR_EXPRESSION "^nacre ${PROJECT_VERSION} \\(built for [^)]+\\)")
nacre_label_tests()
