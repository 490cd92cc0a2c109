"""VTK XML ImageData (``.vti``) writer for cell-centred 2-D fields; ParaView and pyvista open it."""

from __future__ import annotations

import base64
import struct
from pathlib import Path

import numpy as np

from usr_rs.results import atomic_write_bytes


def write_vti(
    path: str | Path, fields: dict[str, np.ndarray], *, h: float, origin: tuple[float, float], time: float
) -> Path:
    """Write ``fields`` (each ``(ny, nx)``, cell data) on a uniform grid of spacing ``h`` [m].

    The file is written atomically; ``time`` is stored as the ``TimeValue`` field data.
    """
    shapes = {np.shape(v) for v in fields.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"fields must all be 2-D arrays of one shape, got shapes {sorted(shapes)}")
    ny, nx = next(iter(shapes))

    def b64(arr: np.ndarray) -> str:
        raw = np.ascontiguousarray(arr, dtype="<f8").tobytes()
        return base64.b64encode(struct.pack("<Q", len(raw)) + raw).decode("ascii")

    arrays = "\n".join(
        f'<DataArray type="Float64" Name="{name}" format="binary">{b64(np.asarray(v))}</DataArray>'
        for name, v in fields.items()
    )
    xml = f"""<?xml version="1.0"?>
<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">
<ImageData WholeExtent="0 {nx} 0 {ny} 0 0" Origin="{origin[0]} {origin[1]} 0" Spacing="{h} {h} {h}">
<FieldData>
<DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{time}</DataArray>
</FieldData>
<Piece Extent="0 {nx} 0 {ny} 0 0">
<CellData>
{arrays}
</CellData>
</Piece>
</ImageData>
</VTKFile>
"""
    p = Path(path)
    atomic_write_bytes(p, xml.encode("ascii"))
    return p


def read_vti(path: str | Path) -> dict[str, np.ndarray]:
    """Read back the cell arrays of a file written by :func:`write_vti` (for tests and scripts)."""
    import re

    text = Path(path).read_text()
    ext = re.search(r'WholeExtent="0 (\d+) 0 (\d+)', text)
    if ext is None:
        raise ValueError(f"{path} is not a .vti file written by usr_rs")
    nx, ny = int(ext.group(1)), int(ext.group(2))
    out = {}
    for name, data in re.findall(r'Name="([^"]+)" format="binary">([^<]+)<', text):
        raw = base64.b64decode(data)
        out[name] = np.frombuffer(raw[8:], dtype="<f8").reshape(ny, nx)
    return out
