"""Rewriting saved model archives, for the tests of corrupt or mismatched files (``from archives import ...``)."""

import json

import numpy as np


def rewrite(src, dst, **changes):
    """Copy the archive `src` to `dst`, replacing fields (None drops one)."""
    with np.load(src) as data:
        fields = {k: data[k] for k in data.files}
    for k, v in changes.items():
        if v is None:
            fields.pop(k)
        else:
            fields[k] = v
    with open(dst, "wb") as fh:
        np.savez(fh, **fields)


def metadata_with(src, **changes):
    """The archive's JSON metadata with entries replaced (None drops one), as a 0-d string array."""
    with np.load(src) as data:
        meta = json.loads(str(data["metadata"]))
    for k, v in changes.items():
        if v is None:
            meta.pop(k)
        else:
            meta[k] = v
    return np.array(json.dumps(meta))
