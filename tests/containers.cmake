# Containers run for real (docs/deployment.md): the image is built once per test run
# (containers_image, a fixture; scripts/containers.sh prepares Docker or podman), then each
# compose demo is brought up, flown, faulted and brought down (tests/containers/).
# Label `containers`; they run in scripts/test.sh's serial pass. Without root and without a
# Docker engine the engine cannot be set up: skipped.
set(SWARM_CONTAINER_TESTS_SKIP 77)
add_test(NAME containers_image
         COMMAND ${PROJECT_SOURCE_DIR}/tests/containers/build_image.sh build)
set_tests_properties(containers_image PROPERTIES LABELS containers TIMEOUT 3000 RESOURCE_GROUPS cpu:${SWARM_COST_ALONE}
                     FIXTURES_SETUP containers_image SKIP_RETURN_CODE ${SWARM_CONTAINER_TESTS_SKIP})
foreach(demo mission1 mission3 scale10)
  add_test(NAME containers_compose_${demo}
           COMMAND ${PROJECT_SOURCE_DIR}/tests/containers/test_compose.sh docker/compose.${demo}.yml)
  set_tests_properties(containers_compose_${demo} PROPERTIES LABELS containers TIMEOUT 900 RESOURCE_GROUPS cpu:${SWARM_COST_ALONE}
                       FIXTURES_REQUIRED containers_image SKIP_RETURN_CODE ${SWARM_CONTAINER_TESTS_SKIP})
endforeach()
# The project's set-up and unit tests on a clean Debian 12 (the Dockerfile's test stage): the
# proof that scripts/setup.sh installs everything, Debian's Node.js 18 included.
add_test(NAME containers_fresh_debian_unit
         COMMAND ${PROJECT_SOURCE_DIR}/tests/containers/build_image.sh fresh-test)
set_tests_properties(containers_fresh_debian_unit PROPERTIES LABELS containers TIMEOUT 3000 RESOURCE_GROUPS cpu:${SWARM_COST_ALONE}
                     FIXTURES_REQUIRED containers_image SKIP_RETURN_CODE ${SWARM_CONTAINER_TESTS_SKIP})
