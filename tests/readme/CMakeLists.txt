# The README's command reference must be the tool's own --help-all output (scripts/update-readme writes it).
add_test(NAME readme_in_step
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_readme.sh $<TARGET_FILE:nacre> ${CMAKE_SOURCE_DIR}/README.md)
