"""Experiment runners that reproduce the paper's tables (``python -m upn_trl.experiments.<name>``)."""
