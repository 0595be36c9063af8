"""The C text of a fixed-point law: :mod:`.emit` (the statements of each function, from the
operation table :mod:`..lowering.ops`), :mod:`.helpers` (``fx_mul``, ``fx_div``,
``fx_isqrt``, ``fx_sincos``), :mod:`.parameter_text` (run-time parameters) and
:mod:`.files` (``<api>.h`` and ``<api>.c``).
"""
