"""File formats beyond the result contract: VTK image data for field dumps (ParaView-readable)."""

from usr_rs.io.vtk import write_vti

__all__ = ["write_vti"]
