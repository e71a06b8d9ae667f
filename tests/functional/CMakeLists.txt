# Functional tests: the whole core on the host HAL with a manual clock.
cr10_test(test_core
  SOURCES test_core.cpp
  LIBS firmware_app firmware_core firmware_config hal_host platform alloc_counter)
