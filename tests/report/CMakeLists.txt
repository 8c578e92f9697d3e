# The demo report (scripts/report): the generator's logic in Python, the page in a real browser.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME report/generator COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report_test.py)
set_tests_properties(report/generator PROPERTIES TIMEOUT 60
  ENVIRONMENT "SERDP_SOURCE_DIR=${PROJECT_SOURCE_DIR};SERDP_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/generator")
# Needs the tools and Debian's chromium + libjs-three (scripts/setup installs them); the
# screenshot is left in build/<preset>/tests/report/html/report.png.
add_test(NAME report/html COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/report_html_test.sh ${PROJECT_BINARY_DIR}/bin
  ${CMAKE_CURRENT_BINARY_DIR}/html)
set_tests_properties(report/html PROPERTIES TIMEOUT 300 PROCESSORS 2)
