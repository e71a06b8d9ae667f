# Unit tests of hal.
