"""The lowering of a law to a fixed-point program, and what the program computes.

:mod:`.ranges` (the declared operating range), :mod:`.parameters` and :mod:`.coefficients`
(run-time parameters, the split ``setup(p) -> q``), :mod:`.graph` (the CasADi instruction
list and its rewrites), :mod:`.nodes` and :mod:`.program` (interval analysis, a Q format per
value), :mod:`.accumulators`, :mod:`.products`, :mod:`.runtime_ops`, :mod:`.trig`;
:mod:`.law` and :mod:`.lowered` (:func:`~.law.fixed_law`, :class:`~.lowered.FixedLaw`);
:mod:`.ops`, the operation table (each operation's integers, its exact value and its C text),
and :mod:`.model`, which runs a program on it bit for bit as the C does.
"""
