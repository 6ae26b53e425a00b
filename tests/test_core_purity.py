"""tuilabel.core must import without textual (core first, UI thin)."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import tuilabel.core


def test_core_imports_without_textual():
    modules = [f"tuilabel.core.{m.name}" for m in pkgutil.iter_modules(tuilabel.core.__path__)]
    assert "tuilabel.core.track" in modules
    code = (
        "import sys\n"
        "sys.modules['textual'] = None  # any import of textual now raises ImportError\n"
        + "".join(f"import {m}\n" for m in modules)
        + "assert not any(k.startswith('textual') and sys.modules[k] for k in sys.modules)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
