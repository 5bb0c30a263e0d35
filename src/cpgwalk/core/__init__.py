"""The compiled core: plain arrays and floats in, arrays out.

Nothing here imports plotting, I/O, progress display or cluster code; `cpgwalk.evaluate`
and `cpgwalk.simulate` are the checked public entry points over these kernels.
"""
