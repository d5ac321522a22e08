"""How a ``Spec`` shows itself in a notebook: its automaton drawn by Graphviz (the
``--emit dot`` picture, guards by name) when ``dot`` is installed, else the readable
text form (``Spec.to_text``). Showing never raises: a missing or failing ``dot`` or an
automaton too large to lay out gives the text, with the reason on top."""

from __future__ import annotations

import html
import shutil
import subprocess
from typing import Any, Optional

# Graphviz lays out a few thousand edges in seconds; beyond that the picture is
# unreadable anyway and the text says more.
MOST_EDGES = 2000
DOT_SECONDS = 10.0
MOST_TEXT_LINES = 200


def svg(dot: str, transitions: int) -> Optional[str]:
    """The automaton as SVG, or None when it cannot be drawn here."""
    return _draw(dot, transitions)[0]


def _draw(dot: str, transitions: int) -> "tuple[Optional[str], str]":
    if transitions > MOST_EDGES:
        return None, f"{transitions} transitions: more than the {MOST_EDGES} drawn; the text form follows"
    program = shutil.which("dot")
    if program is None:
        return None, "Graphviz's dot is not installed: the text form follows"
    try:
        done = subprocess.run([program, "-Tsvg"], input=dot, capture_output=True, text=True, timeout=DOT_SECONDS)
    except (OSError, subprocess.SubprocessError) as e:
        return None, f"dot failed ({type(e).__name__}): the text form follows"
    if done.returncode != 0 or "<svg" not in done.stdout:
        return None, f"dot failed ({done.stderr.strip()[:200]}): the text form follows"
    # From the <svg> element on: the XML prolog and DOCTYPE do not belong inside HTML.
    return done.stdout[done.stdout.index("<svg") :], ""


def _text(spec: Any) -> str:
    lines = spec.to_text().splitlines()
    if len(lines) > MOST_TEXT_LINES:
        rest = len(lines) - MOST_TEXT_LINES
        lines = lines[:MOST_TEXT_LINES] + [f"... {rest} more lines: Spec.to_text() has them all"]
    return "\n".join(lines)


def show_html(spec: Any) -> str:
    """The picture inline, or the text block with why there is no picture."""
    try:
        picture, why = _draw(spec.to_dot(), spec.num_transitions)
        if picture is not None:
            return f"<div>{picture}</div>"
        return f"<div><p><em>{html.escape(why)}</em></p><pre>{html.escape(_text(spec))}</pre></div>"
    except Exception as e:  # showing must never raise in a notebook
        return f"<pre>{html.escape(repr(spec))}\n({html.escape(type(e).__name__)}: {html.escape(str(e))})</pre>"
