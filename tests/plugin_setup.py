"""A plug-in in the ``module:function`` entry-point form (docs/plugins.md): importing this module
registers nothing; ``setup()`` does (it imports :mod:`tests.plugin_sdof`, which registers at
import). A loader that imported the module without calling the function would leave the kind
unknown, which is what ``tests/backend/test_plugins.py`` checks."""
from __future__ import annotations

import importlib


def setup() -> None:
    importlib.import_module("tests.plugin_sdof")
