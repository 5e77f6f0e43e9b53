"""The stored study read and judged: loading runs (``load``), the statistics, the paper's claims
as data and their checks, robustness across readings, seed noise, power, and case-pair
similarity (CKA and the similarity measures).

May import: ``sim/``, ``readings/``, ``runs/``. Never the learner: analysis reads stored numbers,
and no torch.
"""
