"""Every slot of the kernels' parameters, state, inputs, outputs and metrics, declared once.

A region is a table of slots in order: (name with unit, size, meaning; the
listing's variable where there is one). From one table ``Region`` derives

* the row of each slot in that region's per-configuration vector, as module
  constants ``<PREFIX>_<NAME>`` (what ``compile_params``, ``build_plant`` and
  the tests index a configuration's row with) and its length ``N_<REGION>``;
* the kernel's offset of each slot in a *block workspace* (below), as a
  namedtuple whose fields numba folds into constants.

Block workspace (structure of arrays): the kernels run ``LANES``
configurations at once on one flat float64 array in which every slot is a
contiguous run of ``LANES`` values, one per configuration, region after
region. The inner loop over configurations reads ``w[OFF.slot + i]``: one
base, constant offsets, so the compiler vectorises across configurations
without aliasing checks. Slot ``k`` of a sized slot is at ``OFF.slot + k * LANES``.
"""

from __future__ import annotations

from collections import namedtuple

LANES = 64  # configurations per workspace block

SOS_COEFS = 8       # washout: biquad b0 b1 b2 a1 a2, first-order section b0 b1 a1
SOS_STATES = 3      # washout: biquad z0 z1, first-order z2
TABLE_POINTS = 8    # soft-limit table: at most 8 (deg, factor) points
TABLE_SLOTS = 1 + 2 * TABLE_POINTS  # point count, positions, factors
AXES = 3            # pitch, roll, yaw


class Region:
    """The slots of one region, numbered in declaration order."""

    def __init__(self, prefix: str, slots: tuple):
        self.prefix = prefix
        self.slots = slots
        self.row = {}
        n = 0
        for name, size, _meaning in slots:
            if name in self.row:
                raise ValueError(f"slot {name!r} declared twice in region {prefix}")
            self.row[name] = n
            n += size
        self.size = n
        self.names = tuple(name for name, _, _ in slots)

    def constants(self) -> dict:
        """``<PREFIX>_<NAME>`` -> row, for the module that owns the region."""
        return {f"{self.prefix}_{name.upper()}": r for name, r in self.row.items()}

    def offsets(self, base: int):
        """Namedtuple of workspace offsets of this region placed at slot ``base``."""
        kind = namedtuple(f"{self.prefix}Offsets", self.names)
        return kind(*[(base + self.row[name]) * LANES for name in self.names])


# ---- inputs of one frame (named as the history's columns) ------------------------------------
INPUTS = Region("U", (
    ("ax_fps2", 1, "AXP, specific force x at the pilot station, body axes"),
    ("ay_fps2", 1, "AYP"),
    ("az_fps2", 1, "AZP, z down: level flight gives -32.17"),
    ("p_dps", 1, "PBDEG, roll rate"),
    ("qbar_psf", 1, "QBAR, dynamic pressure"),
    ("theta_meas_deg", 1, "PPOS, measured cab pitch"),
    ("phi_meas_deg", 1, "RPOS, measured cab roll"),
    ("psi_meas_deg", 1, "YPOS, measured cab yaw"),
    ("accel_meas_v", 1, "ACCV, raw accelerometer"),
))
N_AIRCRAFT_INPUTS = 5  # the first five come from the aircraft, the rest from the plant

# ---- core parameters (compile_params), one row per configuration ----------------------------
CORE_PARAMS = Region("P", (
    ("dt_s", 1, "DT, frame time"),
    ("xmp_ft", 1, "XMP, gimbal to pilot station"),
    ("ax_scale", 1, "AXSCALE"),
    ("ay_scale", 1, "AYSCALE"),
    ("p_scale", 1, "PBSCALE"),
    ("tau_lp_x_s", 1, "LOWRATEX, floored"),
    ("tau_lp_y_s", 1, "LOWRATEY, floored"),
    ("tau_hp_y_s", 1, "HIRATEY, floored"),
    ("tau_il_s", 1, "HIRATEZ, in-loop washout, floored"),
    ("tau_ol_s", 1, "HIRATEZOL, out-of-loop washout"),
    ("tau_hp_p_s", 1, "HIRATEPB, floored"),
    ("tilt_on", 1, "1 with tilt coordination"),
    ("tilt_mode", 1, "TLTLIMMODE: 0 limit the output, 1 limit the command, 2 off"),
    ("tilt_rate_theta_dps", 1, "TLTLIM_TH"),
    ("tilt_rate_phi_dps", 1, "TLTLIM_PH"),
    ("qdot_lim_dps2", 1, "QDOTLIM"),
    ("rdot_lim_dps2", 1, "RDOTLIM"),
    ("feedback_on", 1, "PIMOT: 1 for AF1/AF2"),
    ("olhp_on", 1, "OLHP: 1 for AF2"),
    ("lpbf_rad_s", 1, "LPBF, accelerometer and reference low-pass break"),
    ("sc1", 1, "ACC_SCALE"),
    ("sc2", 1, "AZSCALE as configured"),
    ("kp", 1, "KP as configured"),
    ("ki_per_s", 1, "KI"),
    ("schedule_on", 1, "ADAPT"),
    ("sched_den_psf", 1, "qbar_hi - qbar_lo (277 psf)"),
    ("sched_qhi_psf", 1, "qbar_hi (411 psf)"),
    ("sched_a", 1, "qbar_hi/den (1.484 in the listing)"),
    ("sched_b", 1, "qbar_lo/den (0.484 in the listing)"),
    ("sched_lo", 1, "KP_LO (AF) or AZSC_200 (CW)"),
    ("sched_hi", 1, "KP_HI (AF) or AZSC_500 (CW)"),
    ("cos_correction", 1, "TEST: bias times cos(pitch)"),
    ("g_per_v", 1, "accelerometer g per volt (2 = 1/(0.5 V/g))"),
    ("bias_j0", 1, "first bias sample at J = 50"),
    ("bias_stride", 1, "frames between bias samples"),
    ("bias_n", 1, "bias samples"),
    ("bias_jlast", 1, "last bias sample frame (85)"),
    ("pitch_min_deg", 1, "PITCHPOS clamp"),
    ("pitch_max_deg", 1, "PITCHPOS clamp"),
    ("roll_max_deg", 1, "ROLLPOS clamp"),
    ("yaw_max_deg", 1, "YAWPOS clamp"),
    ("pitch_v_per_deg", 1, "pitch command volts per degree"),
    ("roll_v_per_deg", 1, "roll command volts per degree"),
    ("yaw_v_per_deg", 1, "yaw command volts per degree"),
    ("volt_limit_v", 1, "command volt clamp"),
    ("z_washout_order", 1, "heave washout order 1, 2, 3"),
    ("y_washout_order", 1, "sway washout order 1, 2, 3"),
    ("startup_listing", 1, "1: the listing's reset (start-up kick)"),
    ("anti_windup", 1, "1: integrators held behind the clamps"),
    ("hold_timeout_s", 1, "input held this long, then the fault fade"),
    ("fade_rate_dps", 1, "fade speed limit"),
    ("fade_accel_dps2", 1, "fade acceleration limit"),
    ("reference_engage", 1, "1: heave input is a_z less the engage reference (0: the listing's -1 g / raw a_z)"),
    ("tau_ref_s", 1, "re-centring time constant of the engage reference (inf: held)"),
    ("return_w_rad_s", 1, "neutral return of the pitch and yaw integrators, natural frequency (0: the listing)"),
    ("return_zeta", 1, "neutral return damping ratio"),
    ("brake_dps2", 1, "braking toward the command limits, deg/s^2 (0: the listing's hard clamp)"),
    ("u_min", INPUTS.size, "plausible range of each input, in input order"),
    ("u_max", INPUTS.size, ""),
    ("u_jump", INPUTS.size, "largest plausible change of each input in one frame"),
    ("z_sos", SOS_COEFS, "heave washout coefficients (orders 2, 3)"),
    ("y_sos", SOS_COEFS, "sway washout coefficients (orders 2, 3)"),
    ("tab_pitch_up", TABLE_SLOTS, "QDOTPOS_FTP soft-limit table"),
    ("tab_pitch_down", TABLE_SLOTS, "QDOTNEG_FTP soft-limit table"),
    ("tab_roll", TABLE_SLOTS, "PDOTCUE_FTP soft-limit table"),
    ("tab_yaw", TABLE_SLOTS, "RDOTCUE_FTP soft-limit table"),
))

# ---- core state, one row per configuration --------------------------------------------------
CORE_STATE = Region("S", (
    ("frame_j", 1, "J, frames since reset"),
    ("az_ref_fps2", 1, "engage reference of a_z: the first good a_z, re-centred with tau_ref_s"),
    ("bias_sum_v", 1, "INIT1 + ... so far (left to right)"),
    ("acc_bias_v", 1, "ACC_BIAS"),
    ("accz_g", 1, "ACCZ, accelerometer less bias, g down, minus 1"),
    ("acc_filt_g", 1, "ACC_FILT"),
    ("afdot_prev_gps", 1, "AFDOTP"),
    ("acc_filt_scale_g", 1, "ACC_FILT_SCALE = ACC_FILT + 1"),
    ("azp_gs_filt", 1, "AZP_GS_FILT, reference low-pass (g/Sc1)"),
    ("azp_gs_dot_prev", 1, "AZP_GS_DOTP"),
    ("zhifiltol", 1, "ZHIFILTOL, out-of-loop washout state"),
    ("azpouthiol", 1, "AZPOUTHIOL, AF reference"),
    ("err_fps2", 1, "ERR"),
    ("ierr_fps2s", 1, "IERR"),
    ("err_prev_fps2", 1, "ERRP"),
    ("kp", 1, "KP in force (scheduled)"),
    ("sc2", 1, "AZSCALE in force (scheduled)"),
    ("axpout_fps2", 1, "AXPOUT, tilt low-pass"),
    ("aypout_fps2", 1, "AYPOUT, tilt low-pass"),
    ("theta_tilt_deg", 1, "THETMOT"),
    ("phi_tilt_deg", 1, "PHIMOT"),
    ("theta_tilt_cmd_deg", 1, "THETMOTC"),
    ("phi_tilt_cmd_deg", 1, "PHIMOTC"),
    ("yhifilt_fps2", 1, "YHIFILT"),
    ("zhifilt_fps2", 1, "ZHIFILT"),
    ("phifilt_dps", 1, "PBHIFILT"),
    ("zhp_pending", 1, "1 until the heave washout has taken its first input"),
    ("qdot_prev_dps2", 1, "QDOTMOTP"),
    ("thetadot_hi_prev_dps", 1, "THETHIDOTP"),
    ("theta_hi_prev_deg", 1, "THETHIP"),
    ("rdot_prev_dps2", 1, "RDOTMOTP"),
    ("psidot_hi_prev_dps", 1, "PSIHIDOTP"),
    ("psi_hi_prev_deg", 1, "PSIHIP"),
    ("phi_hi_prev_deg", 1, "PHIHIP"),
    ("pcue_prev_dps", 1, "PMOTCUEP"),
    ("cmd_deg", AXES, "PITCHPOS, ROLLPOS, YAWPOS as commanded"),
    ("pitch_clamp", 1, "-1, 0, +1: pitch command on a clamp"),
    ("bad_input_s", 1, "time inputs have been held"),
    ("fault", 1, "1 once the fade to neutral is latched"),
    ("z_wash", SOS_STATES, "heave washout state (orders 2, 3)"),
    ("y_wash", SOS_STATES, "sway washout state (orders 2, 3)"),
    ("good", INPUTS.size, "last good inputs, in input order"),
    ("fade_deg", AXES, "fade position per axis"),
    ("fade_dps", AXES, "command rate per axis (the fade's rate once latched)"),
    ("parked", AXES, "1 once the fade has landed the axis on neutral"),
    ("held_n", INPUTS.size, "frames each input has been held in a row"),
))

# ---- outputs of one frame (the frame table's column names) -----------------------------------
OUTPUTS = Region("O", (
    ("theta_cmd_deg", 1, "PITCHPOS"),
    ("phi_cmd_deg", 1, "ROLLPOS"),
    ("psi_cmd_deg", 1, "YAWPOS"),
    ("pitch_cmd_v", 1, "AO61"),
    ("roll_cmd_v", 1, "AO62"),
    ("yaw_cmd_v", 1, "AO63"),
    ("azhf_fps2", 1, "AZPOUTHI: high-passed commanded cab acceleration, down positive"),
    ("amotz_fps2", 1, "AMOTZ: scaled a_z (CW) or scaled feedback command (AF)"),
    ("err_fps2", 1, "ERR: AF error, reference minus filtered accelerometer"),
    ("kp", 1, "KP in force this frame (scheduled for AF)"),
    ("sc2", 1, "AZSCALE in force this frame (scheduled for CW)"),
    ("azol_g", 1, "AZPOUTHIOL: AF reference, g/Sc1, down positive"),
    ("accel_filt_g", 1, "ACC_FILT_SCALE: filtered accelerometer less 1 g, down positive"),
    ("theta_tilt_deg", 1, "THETMOT"),
    ("phi_tilt_deg", 1, "PHIMOT"),
    ("input_held", 1, "1 when an input was replaced by the last good one"),
    ("fault", 1, "1 once the fade to neutral is latched"),
))
OUTPUT_NAMES = OUTPUTS.names

# ---- in-kernel fidelity sums of a closed-loop run ----------------------------------------------
# x = aircraft a_z + g, y = cab a_z + g, both ft/s^2 down positive
METRICS = Region("M", (
    ("n", 1, "frames"),
    ("sum_x", 1, ""),
    ("sum_y", 1, ""),
    ("sum_xx", 1, ""),
    ("sum_yy", 1, ""),
    ("sum_xy", 1, ""),
    ("max_abs_theta_cmd_deg", 1, ""),
    ("sum_theta_cmd_sq", 1, ""),
    ("frames_pitch_clamped", 1, ""),
    ("frames_fault", 1, ""),
))
METRIC_NAMES = METRICS.names

# ---- frame scratch of the block kernels (not part of any configuration's row) -------------------
SCRATCH = Region("T", (
    ("to_fade", 1, "1: this lane takes the fault path this frame"),
    ("to_latch", 1, "1: latch the fault first"),
    ("held", 1, "1: an input was held this frame"),
    ("f_pitch_up", 1, "soft-limit factors of this frame's measured positions"),
    ("f_pitch_down", 1, ""),
    ("f_roll", 1, ""),
    ("f_yaw", 1, ""),
    ("tables_on", 1, "lane 0: 1 when any lane of the block has a soft-limit table"),
    ("tilt_any", 1, "lane 0: 1 when any lane of the block has tilt coordination"),
    ("sos_any", 1, "lane 0: 1 when any lane of the block has a heave or sway washout of order 2 or 3"),
    ("bounds_shared", 1, "lane 0: 1 when every lane of the block has the same input bounds"),
    ("az_dev_fps2", 1, "a_z less the engage reference (the listing: a_z + g)"),
    ("ayhf_fps2", 1, "AYPOUTHI, sway washout output"),
    ("pcue_dps", 1, "PMOTCUE, roll rate cue"),
    ("qdot_dps2", 1, "QDOTMOT within its limit"),
    ("rdot_dps2", 1, "RDOTMOT within its limit"),
))

globals().update(CORE_PARAMS.constants())
globals().update(CORE_STATE.constants())
globals().update(INPUTS.constants())
globals().update(OUTPUTS.constants())
globals().update(METRICS.constants())
N_PARAMS = CORE_PARAMS.size
N_STATE = CORE_STATE.size
N_INPUTS = INPUTS.size
N_OUTPUTS = OUTPUTS.size
N_METRICS = METRICS.size

# ---- the core's block workspace: region after region, LANES values per slot ---------------------
_CORE_REGIONS = (CORE_PARAMS, CORE_STATE, INPUTS, OUTPUTS, SCRATCH, METRICS)
_bases = [0]
for _r in _CORE_REGIONS:
    _bases.append(_bases[-1] + _r.size)
P, S, U, O, T, M = (r.offsets(b) for r, b in zip(_CORE_REGIONS, _bases))
CORE_SLOTS = _bases[-1]
CORE_BLOCK_LEN = CORE_SLOTS * LANES  # float64 values of one block workspace
del _r, _bases
