"""Writing result files so that a reader never sees half of one."""

from __future__ import annotations

import os
import shutil
from pathlib import Path


def write_text_atomically(path: Path, text: str) -> Path:
    """Write text to a temporary file beside path, then rename it over path; return path."""
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(text)
    os.replace(temporary, path)
    return path


def copy_file_atomically(source: Path, target: Path) -> Path:
    """Copy source to a temporary file beside target, then rename it over target; return target."""
    temporary = target.with_name(target.name + ".tmp")
    shutil.copyfile(source, temporary)
    os.replace(temporary, target)
    return target
