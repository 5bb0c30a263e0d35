"""The declarative spec at the bottom of the package: pure data, no I/O, no computation. Every layer
above reads its tables instead of writing the same names again.

`optimizers`: the optimizers by name (factory, extra, library, kind), which the configuration's
choices, the command line's and the missing-library message read.
"""
