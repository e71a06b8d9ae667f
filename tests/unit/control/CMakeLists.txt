# Unit tests of control.
cr10_test(test_shaping SOURCES test_shaping.cpp LIBS control alloc_counter)
