"""Data package: ``tage_data._schemas`` (see tage_data/resources.py). Holds JSON files only."""
