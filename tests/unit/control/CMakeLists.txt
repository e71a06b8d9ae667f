# Unit tests of control.
