"""A run on disk: its files and their atomic writing (``results``), its configuration
(``run_config``) and identity (``identity``: the configuration hash and the behavioural
fingerprint), and the paths run files record, relative to their results root
(``stored_paths``).

May import: ``sim/``, ``readings/``. No torch.
"""
