# Functional tests: the whole core on the host HAL.
