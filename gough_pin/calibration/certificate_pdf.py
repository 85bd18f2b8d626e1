"""The certificate as PDF: the HTML page printed by headless Chromium (``--print-to-pdf``;
as root it needs ``--no-sandbox``; ``--no-pdf-header-footer`` drops the date/URL lines)."""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

from gough_pin.errors import GoughPinError, OutputError
from gough_pin.io.fileio import atomic_path

#: Chromium flags for printing as root on a headless machine (/work/shared/NOTES.md).
PDF_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--no-pdf-header-footer")


def print_pdf(page: str, path: str | os.PathLike[str], timeout_s: float = 180.0) -> Path:
    """Print the HTML ``page`` to the PDF ``path`` with headless Chromium (atomically)."""
    from gough_pin.viewer.screenshot import chromium_path

    try:
        browser = chromium_path()
    except GoughPinError as exc:
        raise OutputError(f"cannot print {path}: {exc}") from None
    with tempfile.TemporaryDirectory(prefix="gough_pin_pdf_") as scratch:
        source = Path(scratch) / "certificate.html"
        source.write_text(page, encoding="utf-8")
        printed = Path(scratch) / "certificate.pdf"
        command = [browser, *PDF_FLAGS, f"--user-data-dir={Path(scratch) / 'profile'}",
                   f"--print-to-pdf={printed}", source.as_uri()]
        try:
            run = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise OutputError(f"cannot print {path}: chromium did not finish in "
                              f"{timeout_s:g} s") from None
        if run.returncode != 0 or not printed.exists() or printed.stat().st_size == 0:
            tail = (run.stderr or "").strip().splitlines()[-1:] or ["no output"]
            raise OutputError(f"cannot print {path}: chromium failed (exit {run.returncode}: "
                              f"{tail[0]})")
        with atomic_path(path) as tmp:
            tmp.write_bytes(printed.read_bytes())
    return Path(path)
