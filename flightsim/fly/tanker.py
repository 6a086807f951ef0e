"""The tanker: a JSBSim heavy transport (the MD-11, a KC-10 relative) flown
straight and level by its own autopilot.

The autopilot is three classical loops at the tanker's own frame rate (the
MD-11's FCS passes the pilot's commands straight to the surfaces, so there is
nothing to disengage):

    altitude hold   theta_cmd = theta_trim + K_h (h_ref - h) - K_hd hdot,  |theta_cmd - theta_trim| <= 3 deg
                    elevator  = e_trim - K_th (theta_cmd - theta) + K_q q      (norm, aft negative)
    track hold      phi_cmd   = K_psi (psi_ref - psi),  |phi_cmd| <= 5 deg
                    aileron   = K_phi (phi_cmd - phi) - K_p p
    autothrottle    throttle  = t_trim + K_v (V_ref - V) + K_vi integral(V_ref - V) dt

Gains are set for the MD-11 at the thesis's two conditions (the bandwidths are
well below its short period: altitude ~0.2 rad/s, speed ~0.1 rad/s), so in
light turbulence the tanker holds its altitude within a few feet, as a
refuelling tanker on autopilot does. Its position defines the formation point.
"""

from __future__ import annotations

import math

from flightsim.errors import FlightsimError
from flightsim.fdm import FDM, KTS_TO_FPS

D2R = math.pi / 180.0
THETA_AUTH_DEG = 3.0
PHI_AUTH_DEG = 5.0


class Tanker:
    """The tanker aircraft and its autopilot; ``step()`` advances one tanker frame."""

    K_H, K_HD = 0.02, 0.08          # deg per ft, deg per ft/s
    K_TH, K_Q = 0.05, 0.3           # elevator norm per deg, per rad/s
    K_PSI = 1.0                     # deg bank per deg heading error
    K_PHI, K_P = 0.02, 0.2          # aileron norm per deg, per rad/s
    K_V, K_VI = 0.01, 0.002         # throttle per ft/s, per ft

    def __init__(self, aircraft: str, ktas: float, alt_ft: float, heading_deg: float, lat_deg: float,
                 lon_deg: float, rate_hz: float) -> None:
        self.fdm = f = FDM(aircraft, rate_hz)
        try:
            trim = f.trim(ktas, alt_ft, lat_deg=lat_deg)
        except FlightsimError as exc:
            raise FlightsimError(f"tanker: {exc}") from None
        if heading_deg:
            # JSBSim's trim flies north; re-run the IC on the wanted heading with the trimmed controls
            f.set_ic(ktas, alt_ft, heading_deg=heading_deg, lat_deg=lat_deg, lon_deg=lon_deg)
            f.exec["ic/alpha-deg"] = trim.alpha_deg
            f.exec.run_ic()
        self.trim = trim
        self.h_ref_ft = alt_ft
        self.v_ref_fps = ktas * KTS_TO_FPS
        self.psi_ref_rad = heading_deg * D2R
        self.theta_trim_deg = trim.theta_deg
        self.elev_trim = f["fcs/elevator-cmd-norm"]
        self.thr_trim = trim.throttle_norm
        self.n_engines = f.n_engines
        self.dt_s = f.dt_s
        self.step = self._autopilot()

    def _autopilot(self):
        """``step()``: the autopilot's commands for this frame, then one JSBSim step (its gains,
        nodes and integrator held as locals: it runs every tanker frame)."""
        node = self.fdm.node
        h, hdot, theta, q, phi, p, psi, vt = (node(n).get_double_value for n in (
            "position/h-sl-ft", "velocities/h-dot-fps", "attitude/theta-deg", "velocities/q-rad_sec",
            "attitude/phi-deg", "velocities/p-rad_sec", "attitude/psi-rad", "velocities/vt-fps"))
        elev = node("fcs/elevator-cmd-norm").set_double_value
        ail = node("fcs/aileron-cmd-norm").set_double_value
        thr_set = [node(f"fcs/throttle-cmd-norm[{i}]").set_double_value for i in range(self.n_engines)]
        run, fdm = self.fdm.exec.run, self.fdm
        h_ref, v_ref, psi_ref, dt = self.h_ref_ft, self.v_ref_fps, self.psi_ref_rad, self.dt_s
        theta_trim, elev_trim, thr_trim = self.theta_trim_deg, self.elev_trim, self.thr_trim
        k_h, k_hd, k_th, k_q, k_psi, k_phi, k_p, k_v, k_vi = (self.K_H, self.K_HD, self.K_TH, self.K_Q, self.K_PSI,
                                                            self.K_PHI, self.K_P, self.K_V, self.K_VI)
        vi = 0.0
        two_pi = 2.0 * math.pi

        def step() -> None:
            nonlocal vi
            th_cmd = theta_trim + max(-THETA_AUTH_DEG, min(THETA_AUTH_DEG, k_h * (h_ref - h()) - k_hd * hdot()))
            elev(max(-1.0, min(1.0, elev_trim - k_th * (th_cmd - theta()) + k_q * q())))
            dpsi = math.remainder(psi_ref - psi(), two_pi) / D2R
            phi_cmd = max(-PHI_AUTH_DEG, min(PHI_AUTH_DEG, k_psi * dpsi))
            ail(max(-1.0, min(1.0, k_phi * (phi_cmd - phi()) - k_p * p())))
            dv = v_ref - vt()
            vi += dv * dt
            thr = max(0.0, min(1.0, thr_trim + k_v * dv + k_vi * vi))
            for set_thr in thr_set:
                set_thr(thr)
            if not run():
                raise FlightsimError(f"tanker: JSBSim stopped at t={fdm.t_s:.3f} s")

        return step
