"""Garment transfer: the 3D displacement field around the body (§4.1, ``field``) and the
sewing-pattern refit (§4.2, ``refit``).

The two halves are independent modules; names are resolved lazily so that importing one does
not pay for the other's kernels.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "TransferConfig": "field",
    "TransferResult": "field",
    "FieldSolve": "field",
    "GarmentOutsideBandError": "field",
    "naive_transfer": "field",
    "transfer_garment": "field",
    "RefitConfig": "refit",
    "RefitResult": "refit",
    "refit_pattern": "refit",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'bolt.transfer' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
