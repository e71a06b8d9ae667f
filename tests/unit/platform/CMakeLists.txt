# Unit tests of platform.
