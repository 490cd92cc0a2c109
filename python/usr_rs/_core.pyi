"""Type stubs for the compiled extension ``usr_rs._core``."""

import numpy as np
import numpy.typing as npt

__version__: str

def snake_matrices(n_links: int) -> list[tuple[str, npt.NDArray[np.float64]]]:
    """Structural matrices D, A, (DDᵀ)⁻¹, D̄, B̄, V, K for ``n_links`` links (eqs. 10, 57)."""

class SnakeMBS:
    """N-link snake multibody model, eqs. (57)-(62); see ``usr_rs.mbs.SnakeMBS``."""

    def __init__(
        self,
        n_links: int,
        a: float,
        b: float,
        c: float,
        rho_s: float,
        *,
        added_mass: float = 0.0,
        added_inertia: float = 0.0,
        added_mass_correction: bool = False,
        integrator: str = "rk4",
    ) -> None: ...
    @property
    def n_links(self) -> int: ...
    @property
    def mass(self) -> float: ...
    @property
    def inertia(self) -> float: ...
    @property
    def half_length(self) -> float: ...
    @property
    def time(self) -> float: ...
    @property
    def state(self) -> dict[str, npt.NDArray[np.float64]]: ...
    def set_state(
        self,
        p_cm: npt.ArrayLike,
        theta: npt.ArrayLike,
        p_cm_dot: npt.ArrayLike,
        theta_dot: npt.ArrayLike,
    ) -> None: ...
    def generalized_coordinates(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def link_poses(self) -> npt.NDArray[np.float64]: ...
    def link_velocities(self) -> npt.NDArray[np.float64]: ...
    def step(
        self,
        dt: float,
        joint_torques: npt.ArrayLike,
        link_forces: npt.ArrayLike | None = None,
        link_torques: npt.ArrayLike | None = None,
        n_sub: int = 1,
    ) -> tuple[float, float]: ...
    def kinetic_energy(self) -> float: ...
    def linear_momentum(self) -> npt.NDArray[np.float64]: ...
    def angular_momentum(self) -> float: ...
    def joint_angles(self) -> npt.NDArray[np.float64]: ...
    def joint_velocities(self) -> npt.NDArray[np.float64]: ...
    def joint_power(self, joint_torques: npt.ArrayLike) -> float: ...
    def heading(self) -> float: ...
