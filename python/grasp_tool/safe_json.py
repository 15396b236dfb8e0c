"""json.loads for input from users and streams: a document nested too deeply for Python's
parser (``[[[[...`` 100000 deep) is a ``json.JSONDecodeError`` (a ValueError, like any other
malformed document) instead of a RecursionError that no caller expects."""
from __future__ import annotations

import json

__all__ = ["loads"]


def loads(text, **kwargs):
    """``json.loads(text, **kwargs)``; raises json.JSONDecodeError for malformed or too deeply
    nested text."""
    try:
        return json.loads(text, **kwargs)
    except RecursionError:
        raise json.JSONDecodeError("nested too deeply", text if isinstance(text, str) else "", 0) from None
