"""The tables: every slot of the kernels' parameters, state, inputs, outputs, scratch and metrics,
and every code of an enumerated option, declared once (numba-free, imports nothing of the kernels).

A region is a table of slots in order: (name with unit, size, meaning; the listing's variable
where there is one). A size is a count, or a tuple of element names (the slot holds one value per
name: ``good`` one per input). ``cueing.gen_slots`` writes from these tables the modules the code
reads, ``cueing._slots`` (core) and ``cueing.plant._slots`` (plant), of explicit constants:

* the row of each slot in that region's per-configuration vector, ``<PREFIX>_<NAME>`` (and
  ``<PREFIX>_<NAME>_<ELEMENT>`` for a named element), and the region's length ``N_<REGION>``;
* the kernel's offset of each slot (and named element) in a *block workspace* (below), as a
  typed NamedTuple whose fields numba folds into constants (``w[S.good_az_fps2 + i]``);
* the code of each enumerated option, ``<PREFIX>_<NAME>`` (its index in the declared names).

Block workspace (structure of arrays): the kernels run ``LANES`` configurations at once on one
flat float64 array in which every slot is a contiguous run of ``LANES`` values, one per
configuration, region after region (``CORE_REGIONS``, then ``PLANT_REGIONS`` in a closed loop).
The inner loop over configurations reads ``w[OFF.slot + i]``: one base, constant offsets, so the
compiler vectorises across configurations without aliasing checks. Element ``k`` of a sized slot
is at ``OFF.slot + k * LANES``.
"""

from __future__ import annotations

from typing import Literal, get_args

LANES = 64  # configurations per workspace block

AXES = ("pitch", "roll", "yaw")
# washout: a biquad (b0 b1 b2 a1 a2, states z0 z1) then a first-order section (b0 b1 a1, state z2)
SOS_COEFS = ("bq_b0", "bq_b1", "bq_b2", "bq_a1", "bq_a2", "fo_b0", "fo_b1", "fo_a1")
SOS_STATES = ("z0", "z1", "z2")
TABLE_POINTS = 8    # soft-limit table: at most 8 (deg, factor) points: its count at TABLE_N,
TABLE_N = 0         # position k at TABLE_X + k, factor k at TABLE_F + k
TABLE_X = 1
TABLE_F = TABLE_X + TABLE_POINTS
TABLE_SLOTS = TABLE_F + TABLE_POINTS
LTI_MAX_ORDER = 8   # largest order of the "lti" / "identified" accelerometer-path state space


class Region:
    """The slots of one region, numbered in declaration order."""

    def __init__(self, prefix: str, slots: tuple, kind: str = ""):
        self.prefix = prefix
        self.kind = kind  # the generated offsets' NamedTuple class name
        self.slots = tuple((name, len(size) if isinstance(size, tuple) else size, meaning)
                           for name, size, meaning in slots)
        self.elements = {name: size for name, size, _ in slots if isinstance(size, tuple)}
        self.row = {}
        n = 0
        for name, size, _meaning in self.slots:
            if name in self.row:
                raise ValueError(f"slot {name!r} declared twice in region {prefix}")
            self.row[name] = n
            n += size
        self.size = n
        self.names = tuple(name for name, _, _ in self.slots)

    def fields(self) -> list[tuple[str, int, str]]:
        """(name, row, meaning) of every slot, each named element of a sized slot after its slot."""
        out = []
        for name, _size, meaning in self.slots:
            out.append((name, self.row[name], meaning))
            for k, element in enumerate(self.elements.get(name, ())):
                out.append((f"{name}_{element}", self.row[name] + k, ""))
        return out


class Enum:
    """An enumerated option: its names (as the configuration spells them) coded by position."""

    def __init__(self, prefix: str, names: tuple[str, ...], meaning: str):
        self.prefix = prefix
        self.names = names
        self.meaning = meaning

    def code(self, name: str) -> float:
        return float(self.names.index(name))


def _upper(name: str) -> str:
    return name.upper().replace("-", "_")


# ---- inputs of one frame (named as the history's columns): the aircraft's, then the plant's ---------
AIRCRAFT_INPUT_SLOTS = (
    ("ax_fps2", 1, "AXP, specific force x at the pilot station, body axes"),
    ("ay_fps2", 1, "AYP"),
    ("az_fps2", 1, "AZP, z down: level flight gives -32.17"),
    ("p_dps", 1, "PBDEG, roll rate"),
    ("qbar_psf", 1, "QBAR, dynamic pressure"),
)
FEEDBACK_INPUT_SLOTS = (
    ("theta_meas_deg", 1, "PPOS, measured cab pitch"),
    ("phi_meas_deg", 1, "RPOS, measured cab roll"),
    ("psi_meas_deg", 1, "YPOS, measured cab yaw"),
    ("accel_meas_v", 1, "ACCV, raw accelerometer"),
)
INPUTS = Region("U", AIRCRAFT_INPUT_SLOTS + FEEDBACK_INPUT_SLOTS, "CoreInputOffsets")
AIRCRAFT_INPUTS = tuple(name for name, _, _ in AIRCRAFT_INPUT_SLOTS)
FEEDBACK_INPUTS = tuple(name for name, _, _ in FEEDBACK_INPUT_SLOTS)

# ---- enumerated options: each coded by its position here ------------------------------------
TiltMode = Literal["output", "command", "off"]
TILT_MODE = Enum("TILT_MODE", get_args(TiltMode), "TLTLIMMODE: 0 limit the output, 1 limit the command, 2 off")
PlantModel = Literal["rigid-beam", "identified", "lti"]
PLANT_MODEL = Enum("MODEL", get_args(PlantModel), "the plant's pitch accelerometer path")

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
    ("tilt_mode", 1, "TLTLIMMODE, a TILT_MODE code"),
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
    ("u_min", INPUTS.names, "plausible range of each input"),
    ("u_max", INPUTS.names, ""),
    ("u_jump", INPUTS.names, "largest plausible change of each input in one frame"),
    ("z_sos", SOS_COEFS, "heave washout coefficients (orders 2, 3)"),
    ("y_sos", SOS_COEFS, "sway washout coefficients (orders 2, 3)"),
    ("tab_pitch_up", TABLE_SLOTS, "QDOTPOS_FTP soft-limit table"),
    ("tab_pitch_down", TABLE_SLOTS, "QDOTNEG_FTP soft-limit table"),
    ("tab_roll", TABLE_SLOTS, "PDOTCUE_FTP soft-limit table"),
    ("tab_yaw", TABLE_SLOTS, "RDOTCUE_FTP soft-limit table"),
), "CoreParamOffsets")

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
    ("good", INPUTS.names, "last good value of each input"),
    ("fade_deg", AXES, "fade position per axis"),
    ("fade_dps", AXES, "command rate per axis (the fade's rate once latched)"),
    ("parked", AXES, "1 once the fade has landed the axis on neutral"),
    ("held_n", INPUTS.names, "frames each input has been held in a row"),
), "CoreStateOffsets")

# ---- outputs of one frame (the frame table's column names) -----------------------------------
COMMAND_SLOTS = (
    ("theta_cmd_deg", 1, "PITCHPOS"),
    ("phi_cmd_deg", 1, "ROLLPOS"),
    ("psi_cmd_deg", 1, "YAWPOS"),
    ("pitch_cmd_v", 1, "AO61"),
    ("roll_cmd_v", 1, "AO62"),
    ("yaw_cmd_v", 1, "AO63"),
)
INTERNAL_SLOTS = (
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
)
OUTPUTS = Region("O", COMMAND_SLOTS + INTERNAL_SLOTS, "CoreOutputOffsets")
COMMANDS = tuple(name for name, _, _ in COMMAND_SLOTS)  # the angles and volts the base is sent
INTERNALS = tuple(name for name, _, _ in INTERNAL_SLOTS)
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
), "MetricOffsets")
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
), "CoreScratchOffsets")


# ---- the plant (motion base): parameters, state, commands in, sensors out, scratch -------------------
# The layout is the same for every model, so plants of any mix of models stack as rows of one
# 2-D array. Angles in deg, rates in deg/s.
PLANT_PARAMS = Region("P", (
    ("model", 1, "a PLANT_MODEL code"),
    ("dt_s", 1, "frame time"),
    ("pitch_deg_per_v", 1, "command angle per volt of the wiring"),
    ("roll_deg_per_v", 1, ""),
    ("yaw_deg_per_v", 1, ""),
    ("pitch_a", 16, "pitch servo cascade, ZOH, 4x4 row-major"),
    ("pitch_b", 4, ""),
    ("pitch_c_alpha", 4, "pitch angular acceleration (deg/s^2) = C x"),
    ("roll_a", 4, "roll servo, ZOH, 2x2 row-major"),
    ("roll_b", 2, ""),
    ("yaw_a", 4, "yaw servo, ZOH, 2x2 row-major"),
    ("yaw_b", 2, ""),
    ("pitch_max_deg", 1, "travel stops and rate limits"),
    ("pitch_min_deg", 1, ""),
    ("pitch_rate_dps", 1, ""),
    ("roll_max_deg", 1, ""),
    ("roll_min_deg", 1, ""),
    ("roll_rate_dps", 1, ""),
    ("yaw_max_deg", 1, ""),
    ("yaw_min_deg", 1, ""),
    ("yaw_rate_dps", 1, ""),
    ("arm_ft", 1, "beam arm, gimbal to cab"),
    ("sensor_height_ft", 1, "accelerometer above the beam"),
    ("pilot_height_ft", 1, "pilot station above the beam"),
    ("sens_v_per_fps2", 1, "accelerometer sensitivity S / g"),
    ("offset_v", 1, "offset + constant bias"),
    ("noise_v", 1, "white noise rms"),
    ("drift_step_v", 1, "drift_v_per_sqrt_s * sqrt(dt)"),
    ("seed", 1, "noise seed (exact in float64)"),
    ("adc_lsb_v", 1, "A/D converter step (0: no converter modelled)"),
    ("adc_max_v", 1, "A/D input range +-max"),
    ("acc_n", 1, "order of the accelerometer-path state space (0 for rigid-beam)"),
    ("acc_a", LTI_MAX_ORDER * LTI_MAX_ORDER, "accelerometer path, ZOH A, row stride LTI_MAX_ORDER"),
    ("acc_b", LTI_MAX_ORDER, ""),
    ("acc_c", LTI_MAX_ORDER, ""),
    ("acc_d", 1, ""),
), "PlantParamOffsets")

# the four pitch slots, in this order, are the servo cascade's state vector x
PLANT_STATE = Region("S", (
    ("pitch_y1_deg", 1, "prefilter output y1 of the pitch servo cascade"),
    ("pitch_y1_dot_dps", 1, "its rate"),
    ("theta_deg", 1, "cab pitch"),
    ("theta_dot_dps", 1, "cab pitch rate"),
    ("phi_deg", 1, "cab roll (then its rate: the roll servo's state vector)"),
    ("phi_dot_dps", 1, ""),
    ("psi_deg", 1, "cab yaw (then its rate)"),
    ("psi_dot_dps", 1, ""),
    ("acc", LTI_MAX_ORDER, "accelerometer-path state x_a (lti / identified)"),
    ("drift_v", 1, "accelerometer drift random walk"),
    ("pitch_cmd_v", 1, "command held over the last frame (feed-through of lti)"),
), "PlantStateOffsets")

PLANT_INPUTS = ("pitch_cmd_v", "roll_cmd_v", "yaw_cmd_v")  # the servo commands, held over a frame

PLANT_FEEDBACK_SLOTS = (
    ("theta_meas_deg", 1, "pitch potentiometer"),
    ("phi_meas_deg", 1, "roll potentiometer"),
    ("psi_meas_deg", 1, "yaw potentiometer"),
    ("accel_meas_v", 1, "cockpit z accelerometer (after the A/D converter)"),
)
PLANT_TRUTH_SLOTS = (
    ("az_cab_fps2", 1, "truth: specific force at the pilot station, z down"),
)
PLANT_OUTPUTS = Region("OUT", PLANT_FEEDBACK_SLOTS + PLANT_TRUTH_SLOTS, "PlantOutputOffsets")
PLANT_FEEDBACK = tuple(name for name, _, _ in PLANT_FEEDBACK_SLOTS)
PLANT_TRUTH = tuple(name for name, _, _ in PLANT_TRUTH_SLOTS)

PLANT_SCRATCH = Region("T", (
    ("acc_next", LTI_MAX_ORDER, "the accelerometer path's next state, before the in-place update"),
    ("dyn_v", 1, "accelerometer-path output C_a x_a + D_a u of lti / identified"),
), "PlantScratchOffsets")

# ---- the closed loop's wiring, each connection once --------------------------------------------
SENSOR_WIRING = (  # (plant output -> core input), read by the core at the start of each frame
    ("theta_meas_deg", "theta_meas_deg"),
    ("phi_meas_deg", "phi_meas_deg"),
    ("psi_meas_deg", "psi_meas_deg"),
    ("accel_meas_v", "accel_meas_v"),
)
COMMAND_WIRING = (  # (core output -> plant input), held by the plant over the frame
    ("pitch_cmd_v", "pitch_cmd_v"),
    ("roll_cmd_v", "roll_cmd_v"),
    ("yaw_cmd_v", "yaw_cmd_v"),
)

# ---- block workspaces: the core's regions, then (closed loop) the plant's ------------------------
CORE_REGIONS = (CORE_PARAMS, CORE_STATE, INPUTS, OUTPUTS, SCRATCH, METRICS)
CORE_OFFSETS = ("P", "S", "U", "O", "T", "M")  # the generated offsets' names, region by region
PLANT_REGIONS = (PLANT_PARAMS, PLANT_STATE, PLANT_OUTPUTS, PLANT_SCRATCH)
PLANT_OFFSETS = ("WP", "WS", "WY", "WT")  # bases of the plant's regions (its kernels take a stride)
