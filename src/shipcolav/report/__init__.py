"""Presentation: the figures' plotting, the claims' tables, the generated sections of the
documents, encounter situations drawn and tabulated (``situations``; a generated set written,
``generated_set``), and watching an episode in the gameplay window.

May import: ``sim/``, ``cases/``, ``readings/``, ``runs/``, ``agent/``, ``analysis/``.

It presents what the analyses give and never needs the grid that trains the runs, so the layer
just below it, the study's, is not among them.
"""
