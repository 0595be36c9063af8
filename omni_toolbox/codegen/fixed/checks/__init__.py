"""What checks a fixed-point export: random inputs of its ranges (:mod:`.inputs`), its error
against the double law (:mod:`.accuracy`, :mod:`.hold`), the refusal of ranges that make no
sense (:mod:`.limits`), its C driven by ctypes (:mod:`.harness`), its verification
(:mod:`.verify`) and the model on campaign plants (:mod:`.montecarlo`).
"""
