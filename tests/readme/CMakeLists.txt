# The README's command reference must be the tool's own --help-all output (scripts/update-readme writes it).
add_test(NAME readme_in_step
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_readme.sh $<TARGET_FILE:nacre> ${CMAKE_SOURCE_DIR}/README.md)

# `nacre --version` names the version and the instruction set the build targets (README, "Other scripts").
add_test(NAME nacre_version COMMAND $<TARGET_FILE:nacre> --version)
set_tests_properties(nacre_version PROPERTIES
                     PASS_REGULAR_EXPRESSION "^nacre ${PROJECT_VERSION} \\(built for [^)]+\\)")
