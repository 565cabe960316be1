"""An independent check of the CF conventions penrisk's files claim (CF-1.10).

The CF checker (cfchecker) needs the UDUNITS-2 C library installed system-wide; cf_units
brings its own copy, so units are parsed by UDUNITS here as there.  The rules checked are
those a reader of penrisk's files relies on: ``Conventions``, ``source`` and ``history``
are set; every variable says what it is (``long_name`` or ``standard_name``); every units
string is one UDUNITS accepts and none is empty; a flag variable has as many meanings as
values, values of the variable's own type, and no units; strings have no units.
"""

from __future__ import annotations

import numpy as np
import xarray as xr


def cf_problems(ds_or_path, *, decoded: bool = False) -> list[str]:
    """Every way ``ds_or_path`` breaks the rules above (empty: none)."""
    import cf_units

    if isinstance(ds_or_path, xr.Dataset):
        ds = ds_or_path
    else:
        # undecoded: the types and attributes as stored in the file
        ds = xr.open_dataset(ds_or_path, engine="h5netcdf", decode_cf=decoded)
    problems = []
    if not str(ds.attrs.get("Conventions", "")).startswith("CF-"):
        problems.append(f"Conventions is {ds.attrs.get('Conventions')!r}")
    for key in ("source", "history"):
        if not ds.attrs.get(key):
            problems.append(f"global attribute {key} is missing")
    for name, var in ds.variables.items():
        a = var.attrs
        if not (a.get("long_name") or a.get("standard_name")):
            problems.append(f"{name}: no long_name")
        is_text = var.dtype.kind in "USO"
        if "flag_values" in a or "flag_meanings" in a:
            values = np.atleast_1d(a.get("flag_values", []))
            meanings = str(a.get("flag_meanings", "")).split()
            if len(values) != len(meanings):
                problems.append(f"{name}: {len(values)} flag_values, {len(meanings)} meanings")
            if var.dtype.kind != "b" and values.dtype != var.dtype:
                problems.append(f"{name}: flag_values {values.dtype} on a {var.dtype} variable")
            if "units" in a:
                problems.append(f"{name}: a flag variable with units {a['units']!r}")
            continue
        if "units" in a:
            units = a["units"]
            if is_text:
                problems.append(f"{name}: a string variable with units {units!r}")
            elif not isinstance(units, str) or not units.strip():
                problems.append(f"{name}: units {units!r} is empty")
            else:
                try:
                    cf_units.Unit(units)
                except ValueError as exc:
                    problems.append(f"{name}: units {units!r} are not UDUNITS ({exc})")
                if units.strip() in ("g0", "g"):
                    # UDUNITS reads g0 as gram^0 and g as gram: never a deceleration
                    problems.append(f"{name}: units {units!r} (UDUNITS: gram)")
    return problems
