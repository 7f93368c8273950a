"""``python -m app.cli``: the same entry point as the ``fuzzyride`` console script."""

from app.cli.main import entry

entry()
