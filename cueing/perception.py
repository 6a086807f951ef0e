"""The vestibular perception models, one declaration for the fidelity metrics
(``flightsim.fidelity.metrics``) and the MPC's perceived-cue cost (``cueing.mpc``).

Continuous transfer functions, coefficients in powers of s, highest first (``scipy.signal``'s order):

    otolith (specific force -> perceived specific force), Young & Meiry (1968):
        H_oto(s) = K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1)),
        K = 0.4, tau_a = 13.2 s, tau_L = 5.33 s, tau_s = 0.66 s;
    semicircular canal (angular rate -> perceived angular rate), Telban & Cardullo:
        H_scc(s) = tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s + 1)),  tau_L = 5.73 s, tau_a = 80 s.

No numba and no scipy at import (``state_space`` imports ``scipy.signal`` when called).
"""

from __future__ import annotations

import numpy as np

# Young & Meiry (1968), "A revised dynamic otolith model", Aerospace Medicine 39(6):
# afferent response to specific force K (tau_a s + 1)/((tau_L s + 1)(tau_s s + 1)).
OTOLITH_K = 0.4
OTOLITH_TAU_A_S = 13.2
OTOLITH_TAU_L_S = 5.33
OTOLITH_TAU_S_S = 0.66
OTOLITH_NUM_S = (OTOLITH_K * OTOLITH_TAU_A_S, OTOLITH_K)
OTOLITH_DEN_S = (OTOLITH_TAU_L_S * OTOLITH_TAU_S_S, OTOLITH_TAU_L_S + OTOLITH_TAU_S_S, 1.0)

# Semicircular-canal model with adaptation (Telban & Cardullo, NASA/CR-2005-213747), perceived angular
# rate over angular rate: tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s + 1)); the cupula's short time constant
# (5 ms) lies beyond the 30 Hz Nyquist frequency of a 60 Hz frame and is left out.
CANAL_TAU_L_S = 5.73
CANAL_TAU_A_S = 80.0
CANAL_NUM_S = (CANAL_TAU_L_S * CANAL_TAU_A_S, 0.0, 0.0)
CANAL_DEN_S = (CANAL_TAU_L_S * CANAL_TAU_A_S, CANAL_TAU_L_S + CANAL_TAU_A_S, 1.0)

OTOLITH = (OTOLITH_NUM_S, OTOLITH_DEN_S)
CANAL = (CANAL_NUM_S, CANAL_DEN_S)


def state_space(tf) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of a realisation of ``tf`` = (num, den) in s (``scipy.signal.tf2ss``, the
    controller canonical form): x' = A x + B u, y = C x + D u."""
    from scipy.signal import tf2ss

    return tf2ss(*tf)
