"""MkDocs hook: the docstrings' Sphinx roles (``:func:`x```, ``:class:`~a.b.C```) as code.

The docstrings are written for both readers of the source and this site; mkdocstrings
renders a role's backticks as ``<code>`` and leaves the role's name in front of it. This
drops the name (and a leading ``~``, keeping the last component as Sphinx does)."""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|attr|data|exc|obj|const):"
                   r"<code>(~?)([^<]+)</code>")


def _code(match: re.Match) -> str:
    tilde, target = match.groups()
    return f"<code>{target.rsplit('.', 1)[-1] if tilde else target}</code>"


def on_page_content(html: str, **kwargs) -> str:
    return _ROLE.sub(_code, html)
