"""The science of ICPL: games, domains, robot learners, simulated humans and their interaction.

Pure code: numpy arrays and frozen dataclasses in and out, randomness only through an explicit
``numpy.random.Generator``, no I/O and no web imports.
"""
