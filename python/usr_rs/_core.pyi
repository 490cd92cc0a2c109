"""Type stubs for the compiled extension ``usr_rs._core``."""

import numpy as np
import numpy.typing as npt

__version__: str

def snake_matrices(n_links: int) -> list[tuple[str, npt.NDArray[np.float64]]]:
    """Structural matrices D, A, (DDᵀ)⁻¹, D̄, B̄, V, K for ``n_links`` links (eqs. 10, 57)."""
