# The Python client (clients/python) under unittest, with Debian's Python (TOOLCHAIN.md: the
# python3 first on PATH may be another one that cannot see python3-numpy/h5py). The tests that
# start cupd run in a network namespace of their own (tests/support/netns_run.sh), as the C++
# integration tests do: the simulated lab's camera needs 127.0.0.1:3956 to itself.
set(CUP_PYTHON /usr/bin/python3 CACHE FILEPATH "Python 3 (>= 3.9) for the Python client's tests")
if(NOT EXISTS "${CUP_PYTHON}")
    message(STATUS "No ${CUP_PYTHON}: the Python client's tests are left out")
    return()
endif()

set(_pyEnv
    "PYTHONPATH=${CMAKE_SOURCE_DIR}/clients/python:${CMAKE_CURRENT_SOURCE_DIR}"
    "CUP_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
    "CUPD=$<TARGET_FILE:cupd>"
    "PYTHONDONTWRITEBYTECODE=1"
    "OMP_WAIT_POLICY=PASSIVE")
set(_netns /bin/sh "${CMAKE_SOURCE_DIR}/tests/support/netns_run.sh" 127.0.0.7)
# A case skips (not passes) when no namespace can be made.
set(_skipWhen "needs a network namespace of its own")

function(cup_add_python_test name module label)
    cmake_parse_arguments(ARG "NETNS" "TIMEOUT" "" ${ARGN})
    set(command "${CUP_PYTHON}" -m unittest -v ${module})
    if(ARG_NETNS)
        set(command ${_netns} ${command})
    endif()
    add_test(NAME ${name} COMMAND ${command} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(${name} PROPERTIES LABELS "${label}" ENVIRONMENT "${_pyEnv}"
                         SKIP_REGULAR_EXPRESSION "${_skipWhen}" TIMEOUT ${ARG_TIMEOUT})
endfunction()

cup_add_python_test(python.offline test_offline unit TIMEOUT 60)
cup_add_python_test(python.daemon test_daemon integration NETNS TIMEOUT 300)
# Sweeps through the client and the example script: the daemon's side of sweeps runs under the
# sanitizers in the C++ Sweep.* tests, so this one (3 min there) runs in Release only.
cup_add_python_test(python.example_sweep test_example_sweep "integration;slow" NETNS TIMEOUT 600)
# pip install into a fresh venv: nothing of cupd's build in it, so once is enough (`slow` keeps
# it out of the sanitizer pass).
cup_add_python_test(python.install test_install "unit;slow" TIMEOUT 300)
