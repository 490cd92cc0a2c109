"""Joint controller (13): feedback linearisation of the joint dynamics (10e).

    u = m (DDᵀ)⁻¹ [(cn/m) v_φ - (cp/m) vt A Dᵀ φ + ū],   ū = φ̈d - Kφ1 (v_φ - φ̇d) - Kφ2 (φ - φd)

Inserted into (10e) this gives the joint error dynamics (14): φ̃̈ + Kφ1 φ̃̇ + Kφ2 φ̃ = 0.
Joint vectors are (n, B) columns; gains and model coefficients are scalars or (B,) arrays.
"""

from __future__ import annotations

from usr_rs.controllers.gait import phid_rate


def reference_derivatives(terms, dlam, dphi0, ulam, uphi):
    """φ̇d and φ̈d of the gait (12) with λ̈ = uλ, φ̈0 = uφ (``terms``: :class:`GaitTerms`)."""
    dphid = phid_rate(terms, dlam, dphi0)
    ddphid = terms.phid_l * ulam - terms.a1 * dlam**2 + (terms.g2pp * dphi0**2 + terms.g2p * uphi)
    return dphid, ddphid


def joint_gains(params, mats) -> dict:
    """The keyword arguments of :func:`joint_control` from parameters with ``m, cn, cp, k_phi1, k_phi2``
    (a TableI or a batch of them) and :class:`usr_rs.model.Matrices`."""
    p = params
    return dict(m=p.m, cn=p.cn, cp=p.cp, k_phi1=p.k_phi1, k_phi2=p.k_phi2, DDt_inv=mats.DDt_inv, ADt=mats.ADt)


def joint_control(phi, vphi, vt, phid, dphid, ddphid, *, m, cn, cp, k_phi1, k_phi2, DDt_inv, ADt):
    """Joint torques u (n, B) of (13) and the commanded joint acceleration ū."""
    ubar = ddphid - k_phi1 * (vphi - dphid) - k_phi2 * (phi - phid)
    u = m * (DDt_inv @ ((cn / m) * vphi - (cp / m) * vt * (ADt @ phi) + ubar))
    return u, ubar
