"""MkDocs hook: the docstrings' Sphinx roles (``:func:`x```, ``:class:`~a.b.C```) shown as code.

mkdocstrings renders a role's target as inline code but leaves the role's name before it; this
drops the name (and a leading ``~``, which in Sphinx keeps only the last dotted part).
"""

import re

_ROLE = re.compile(r":(?:mod|func|class|meth|attr|data|exc|obj|const|ref):(<code>)")
_TILDE = re.compile(r"<code>~((?:[\w]+\.)*)([\w]+)</code>")


def on_page_content(html: str, **kwargs) -> str:
    """Applied to every page's HTML after rendering."""
    return _TILDE.sub(r"<code>\2</code>", _ROLE.sub(r"\1", html))
