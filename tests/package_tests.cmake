# find_package(bnr) -> bnr::bnr works from an installed tree.
add_test(NAME package.ConsumerBuildsAgainstInstalledPackage
  COMMAND ${CMAKE_COMMAND} -DBNR_BINARY_DIR=${CMAKE_BINARY_DIR} -DBNR_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_BINARY_DIR}/package-test -P ${CMAKE_CURRENT_LIST_DIR}/package/run_consumer.cmake)
set_tests_properties(package.ConsumerBuildsAgainstInstalledPackage PROPERTIES
  ENVIRONMENT "${BNR_TEST_ENVIRONMENT}" TIMEOUT 300)
