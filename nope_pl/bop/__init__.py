"""BOP datasets: reader, the project's own cluttered BOP scenes, the challenge's errors.

So far: :mod:`nope_pl.bop.dataset` (the reader) and :mod:`nope_pl.bop.metrics` (VSD, MSSD, MSPD,
symmetries from ``models_info.json``). Not yet: the scene writer, the `bop` command.
"""
