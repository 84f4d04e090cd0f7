"""Data package: ``tage_data._recipes`` (see tage_data/resources.py). Holds JSON files only."""
