# Runs at build time (cmake -P) for the web_ui target: `npm ci` when web/node_modules is
# missing or older than package-lock.json, then `npm run build` (type check + Vite bundle
# into web/dist). A file lock serialises builds from several build directories that share
# this source tree. Inputs: NPM, WEB_DIR, STAMP.
file(LOCK ${WEB_DIR}/node_modules.lock GUARD PROCESS TIMEOUT 900 RESULT_VARIABLE lock_result)
if(NOT lock_result STREQUAL "0")
  message(FATAL_ERROR "web: could not lock ${WEB_DIR}/node_modules.lock: ${lock_result}")
endif()

set(installed ${WEB_DIR}/node_modules/.package-lock.json)  # written by npm ci / npm install
if(NOT EXISTS ${installed} OR ${WEB_DIR}/package-lock.json IS_NEWER_THAN ${installed})
  message(STATUS "web: npm ci")
  execute_process(COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error
                  WORKING_DIRECTORY ${WEB_DIR} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "web: npm ci failed (${rc}); is the npm registry reachable? (docs/ui.md)")
  endif()
endif()

execute_process(COMMAND ${NPM} run --silent build
                WORKING_DIRECTORY ${WEB_DIR} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "web: npm run build failed (${rc})")
endif()
file(TOUCH ${STAMP})
