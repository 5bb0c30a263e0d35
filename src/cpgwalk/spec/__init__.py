"""The declarative spec at the bottom of the package: pure data, no I/O, no computation. Every layer
above reads its tables instead of writing the same names again.

`genes`: the neurons, the connection template, the genes, the feedback paths (`FEEDBACK_PATHS`, one
record each) and the layouts made of them; `params`: the decoded parameter vector; `descriptors`: the
gait descriptors; `optimizers`: the optimizers by name (factory, extra, library, kind), which the
configuration's choices, the command line's and the missing-library message read.
"""
