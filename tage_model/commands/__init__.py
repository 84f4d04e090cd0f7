"""The model's ``tage`` commands (registered under the ``tage.commands`` entry points in pyproject.toml)."""
