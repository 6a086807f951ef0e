"""Write ``f18.xml`` and ``Engines/F404.xml`` from the public data in README.md.

Run ``python aircraft/f18/generate.py`` after changing a number here; the
XML files are the generated, committed artefacts that JSBSim reads. Every
constant below is cited in README.md (section names in the comments).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # run as a script from the checkout: its cueing.constants

from cueing.constants import G_FPS2  # noqa: E402

# --- README "Geometry and mass" -------------------------------------------------
S_FT2, B_FT, CBAR_FT = 400.0, 37.42, 11.52
IXX, IYY, IZZ, IXZ = 22789.0, 176809.0, 191744.0, -2305.0
EMPTY_LB, FUEL_LB = 24000.0, 10000.0
CG_X_IN = 384.0                      # structural x aft of the nose tip; 24 % MAC (datum is ours)
EYE_X_IN, EYE_Z_IN = 186.0, 36.0     # pilot eye: 16.5 ft ahead of, 3 ft above the CG
ENGINE_X_IN, ENGINE_Y_IN = 600.0, 20.0

# --- README "Aerodynamics": Chakraborty, Seiler & Balas (2011), alpha in rad ---
POLY = {
    "CL_a":  [-0.0204, 5.677, -5.4246, 1.1645],
    "CL_ds": [0.5725, 0.4055, -2.6975, 2.1852],
    "CD_a":  [-1.4994, -0.1995, 6.3971, -5.7341, 1.4610],
    "CD_ds": [0.0366, -0.2739, 4.2360, -3.8578],
    "CY_b":  [-0.7344, 0.2654, -0.1926],
    "CY_da": [-0.1656, -0.2403, 1.5317, -0.8500],
    "CY_dr": [0.2054, 0.4082, -1.6921, 0.9351],
    "Cl_b":  [-0.0556, -0.4153, -0.3620, 2.3843, -1.6196],
    "Cl_da": [0.1424, -0.0516, -0.2646, 0.1989],
    "Cl_dr": [0.0129, 0.0014, 0.0083, -0.0274],
    "Cl_p":  [-0.3540, 0.2377],
    "Cl_r":  [0.1983, 0.7804, -1.0871],
    "Cm_a":  [-0.0866, 0.5110, -1.2897],
    "Cm_ds": [-0.9051, -0.3245, 0.9338],
    "Cm_q":  [-4.1186, 10.9921, -68.5641, 64.7190],
    "Cn_b":  [0.0885, 0.0329, -0.3816],
    "Cn_da": [0.0104, 0.0584, -0.3413, 0.2694],
    "Cn_dr": [-0.0780, -0.0176, 0.5564, -0.8980, 0.3899],
    "Cn_p":  [0.0792, -0.0881],
    "Cn_r":  [-0.4326, -0.1307],
}
CD_CONST = 1.5036
DCD0 = 0.020          # README "Drag correction"
DCMA = -1.2           # README "Static-stability correction", per rad
ALPHA_REF = 0.08      # rad, where the correction is zero
ALPHA_FULL, ALPHA_FADE = 0.10, 0.40   # rad, correction slope full below, zero above
ALPHA_LIMITS_DEG = (-10.0, 30.0)   # trim search range (JSBSim alphalimits)
ALPHA_BP = [round(-0.20 + 0.025 * i, 3) for i in range(45)]   # -0.20 .. 0.90 rad

# --- README "Flight-control system": surface limits ------------------------------------------------------------
STAB_MIN, STAB_MAX = math.radians(-24.0), math.radians(10.5)
STAB_LAG_RAD_S = 30.0                # first-order actuator bandwidth
AIL_MAX = math.radians(25.0)
RUD_MAX = math.radians(30.0)

# --- README "Flight-control system" -----------------------------------------------
NZ_AFT_G, NZ_FWD_G = 6.5, 4.0        # C* command per unit stick near neutral, aft / forward, g
NZ_AFT_FULL_G = 20.5                 # C* command at full aft stick (above every cap below)
STICK_KNEE = 0.25                    # aft stick is linear up to this, then adds a cubic
STICK_CUBIC_G = (NZ_AFT_FULL_G - NZ_AFT_G) / (1.0 - STICK_KNEE) ** 3
N_LIMIT_G = 7.5                      # g limiter: body-axis load factor at the CG (accelerations/Nz)
CSTAR_CAP_MARGIN = 1.7               # C* command cap over the steady-pull C* at the g or alpha limit
GLIM_K = 2.0                         # g limiter: g of C* error per g of load-factor margin
GLIM_TAU_S = 0.22                    # g limiter lead on the estimated load-factor rate at GLIM_TAU_QBAR, s
GLIM_TAU_QBAR, GLIM_TAU_POWER = 412.0, 1.5   # the lead scales as qbar^GLIM_TAU_POWER
GLIM_ADOT_DEADBAND = math.radians(5.0)  # alpha_dot below this (a slow pull, speed bleeding) gets no lead
ALPHA_LIMIT_DEG = 26.0               # alpha limiter (README "Pitch CAS": stabilator authority, LCDP)
ALIM_K_G_RAD = 60.0                  # alpha limiter gain at QBAR_REF, g of C* error per rad, ~ qbar
ALIM_TAU_S = 0.6                     # alpha limiter lead at QBAR_REF, s
ALIM_TAU_POWER = 1.0                 # the lead scheduled as qbar^-ALIM_TAU_POWER
VCO_FPS = 400.0                      # C* crossover speed
QBAR_REF = 134.0                     # gains below are for this qbar, scheduled ~ 1/qbar
PITCH_KP, PITCH_KI, PITCH_KQ = 0.07, 0.22, 0.40
PITCH_FF_MAX_G = 2.0                 # the feed-forward acts on the (capped) command up to +-this, g
PITCH_KFF = 0.03                      # rad stabilator per g of C* command, at QBAR_REF
PITCH_ERR_POWER = 1.0                # C* error gains scheduled as qbar^-PITCH_ERR_POWER
PITCH_KQ_POWER = 0.7                 # the airframe's own damping grows more slowly than qbar
ROLL_PMAX = math.radians(180.0)
ROLL_FF, ROLL_KP = 2.4, 0.25
YAW_KR, YAW_TAU_S = 1.5, 1.0
YAW_KBETA = 1.5                      # rad rudder per rad sideslip at QBAR_REF
YAW_KP = 1.0                         # roll-rate crossfeed: Cn_p / -Cn_dr, times b/2V
AT_KP, AT_KI = 0.02, 0.004           # per kt, per kt s

# --- README "Engines": F404-class, Mattingly installed-thrust lapse ---------------
MIL_LBF, MAX_LBF = 10700.0, 16000.0
TSFC, ATSFC, BYPASS = 0.81, 1.74, 0.34
THROTTLE_RATIO = 1.0


def poly(c: list[float], a: float) -> float:
    return sum(k * a**i for i, k in enumerate(c))


def table1(prop: str, values, indent: str) -> str:
    rows = "\n".join(f"{indent}  {a:7.3f} {v: .6f}" for a, v in values)
    return (f"{indent}<table>\n{indent} <independentVar>{prop}</independentVar>\n"
            f"{indent} <tableData>\n{rows}\n{indent} </tableData>\n{indent}</table>")


def alpha_table(values, indent="      ") -> str:
    return table1("aero/alpha-rad", [(a, values(a)) for a in ALPHA_BP], indent)


def coef(name: str, desc: str, factors: list[str], values, indent="    ") -> str:
    props = "\n".join(f"{indent}  {f}" for f in factors)
    return (f'{indent}<function name="aero/coefficient/{name}">\n'
            f"{indent} <description>{desc}</description>\n"
            f"{indent} <product>\n{props}\n{alpha_table(values, indent + '  ')}\n"
            f"{indent} </product>\n{indent}</function>")


def P(prop: str) -> str:
    return f"<property>{prop}</property>"


QS = [P("aero/qbar-psf"), P("metrics/Sw-sqft")]
QSB = QS + [P("metrics/bw-ft")]
QSC = QS + [P("metrics/cbarw-ft")]


def dcm(a: float) -> float:
    """Static-stability correction: slope DCMA up to ALPHA_FULL, fading linearly to zero
    at ALPHA_FADE (where the polynomial alone is stable), zero at ALPHA_REF."""
    def integral(x: float) -> float:    # integral of the slope from 0 to x
        if x <= ALPHA_FULL:
            return DCMA * x
        w = ALPHA_FADE - ALPHA_FULL
        y = min(x, ALPHA_FADE) - ALPHA_FULL
        return DCMA * (ALPHA_FULL + y - y * y / (2.0 * w))
    return integral(a) - integral(ALPHA_REF)


def cm_basic(a: float) -> float:
    return poly(POLY["Cm_a"], a) + dcm(a)


def cn_slope(a: float, h: float = 1e-4) -> float:
    """dCN/dalpha of the basic polynomials, CN = CL cos(a) + CD sin(a), stabilator at zero."""
    def cn(x: float) -> float:
        return poly(POLY["CL_a"], x) * math.cos(x) + (poly(POLY["CD_a"], x) + CD_CONST + DCD0) * math.sin(x)
    return (cn(a + h) - cn(a - h)) / (2.0 * h)


def cn_at_alpha_limit() -> float:
    """Body normal-force coefficient CL cos(a) + CD sin(a) at the alpha limit, stabilator trimming
    the pitching moment (pitch-rate term neglected): the alpha limiter's command cap."""
    a = math.radians(ALPHA_LIMIT_DEG)
    ds = -cm_basic(a) / poly(POLY["Cm_ds"], a)
    cl = poly(POLY["CL_a"], a) + poly(POLY["CL_ds"], a) * ds
    cd = poly(POLY["CD_a"], a) + CD_CONST + DCD0 + poly(POLY["CD_ds"], a) * ds
    return cl * math.cos(a) + cd * math.sin(a)


def aerodynamics() -> str:
    ds, da, dr = P("fcs/elevator-pos-rad"), P("fcs/aileron-pos-rad"), P("fcs/rudder-pos-rad")
    beta = P("aero/beta-rad")
    c = {k: (lambda a, k=k: poly(POLY[k], a)) for k in POLY}
    drag = "\n".join([
        coef("CD_alpha", "drag polynomial in alpha times cos(beta)",
             QS + ["<cos>" + beta + "</cos>"], c["CD_a"]),
        '    <function name="aero/coefficient/CD_const">\n'
        "     <description>constant of the polynomial model plus delta-CD0 (README)</description>\n"
        f"     <product>\n      {QS[0]}\n      {QS[1]}\n      <value>{CD_CONST + DCD0:.4f}</value>\n"
        "     </product>\n    </function>",
        coef("CD_ds", "drag due to stabilator", QS + [ds], c["CD_ds"]),
    ])
    side = "\n".join([
        coef("CY_beta", "side force due to sideslip", QS + [beta], c["CY_b"]),
        coef("CY_da", "side force due to aileron", QS + [da], c["CY_da"]),
        coef("CY_dr", "side force due to rudder", QS + [dr], c["CY_dr"]),
    ])
    lift = "\n".join([
        coef("CL_alpha", "lift polynomial in alpha times cos(2 beta / 3)",
             QS + ["<cos><product><value>0.6666667</value>" + beta + "</product></cos>"],
             c["CL_a"]),
        coef("CL_ds", "lift due to stabilator", QS + [ds], c["CL_ds"]),
    ])
    roll = "\n".join([
        coef("Cl_beta", "roll due to sideslip", QSB + [beta], c["Cl_b"]),
        coef("Cl_da", "roll due to aileron", QSB + [da], c["Cl_da"]),
        coef("Cl_dr", "roll due to rudder", QSB + [dr], c["Cl_dr"]),
        coef("Cl_p", "roll damping", QSB + [P("aero/bi2vel"), P("velocities/p-aero-rad_sec")],
             c["Cl_p"]),
        coef("Cl_r", "roll due to yaw rate", QSB + [P("aero/bi2vel"), P("velocities/r-aero-rad_sec")],
             c["Cl_r"]),
    ])
    pitch = "\n".join([
        coef("Cm_alpha", "pitching moment in alpha, with the static-stability correction",
             QSC, cm_basic),
        coef("Cm_ds", "pitching moment due to stabilator", QSC + [ds], c["Cm_ds"]),
        coef("Cm_q", "pitch damping", QSC + [P("aero/ci2vel"), P("velocities/q-aero-rad_sec")],
             c["Cm_q"]),
    ])
    yaw = "\n".join([
        coef("Cn_beta", "yaw due to sideslip", QSB + [beta], c["Cn_b"]),
        coef("Cn_da", "yaw due to aileron", QSB + [da], c["Cn_da"]),
        coef("Cn_dr", "yaw due to rudder", QSB + [dr], c["Cn_dr"]),
        coef("Cn_p", "yaw due to roll rate", QSB + [P("aero/bi2vel"), P("velocities/p-aero-rad_sec")],
             c["Cn_p"]),
        coef("Cn_r", "yaw damping", QSB + [P("aero/bi2vel"), P("velocities/r-aero-rad_sec")],
             c["Cn_r"]),
    ])
    axes = [("DRAG", drag), ("SIDE", side), ("LIFT", lift),
            ("ROLL", roll), ("PITCH", pitch), ("YAW", yaw)]
    body = "\n".join(f'  <axis name="{n}">\n{x}\n  </axis>' for n, x in axes)
    limits = ('  <alphalimits unit="DEG">\n'
              f'   <min>{ALPHA_LIMITS_DEG[0]}</min>\n   <max>{ALPHA_LIMITS_DEG[1]}</max>\n'
              '  </alphalimits>')
    return f" <aerodynamics>\n{limits}\n{body}\n </aerodynamics>"


def qbar_schedule(name: str, inp: str, gain: float, power: float = 1.0) -> str:
    """Gain x (QBAR_REF / qbar)^power, flat below 40 psf and above 900 psf."""
    rows = [(q, gain * (QBAR_REF / q) ** power) for q in (40.0, 60.0, 90.0, 134.0, 200.0, 300.0, 411.0, 600.0, 900.0)]
    data = "\n".join(f"      {q:6.1f} {g: .6f}" for q, g in rows)
    return (f'   <scheduled_gain name="{name}">\n    <input>{inp}</input>\n    <table>\n'
            f"     <independentVar>aero/qbar-psf</independentVar>\n     <tableData>\n{data}\n"
            "     </tableData>\n    </table>\n   </scheduled_gain>")


def fcs() -> str:
    g = G_FPS2
    return f"""\
 <flight_control name="F18 CAS">
  <property value="1">fcs/cas-enable</property>
  <property value="0">ap/autothrottle-enable</property>
  <property value="0">ap/airspeed-setpoint-kt</property>

  <channel name="Pitch CAS">
   <!-- C* = (Nz - cos(theta) cos(phi)) + q Vco / g, in g; zero in any steady straight flight -->
   <fcs_function name="fcs/pitch-cstar-g">
    <function>
     <sum>
      <property>accelerations/Nz</property>
      <product><value>-1</value>
       <cos><property>attitude/theta-rad</property></cos>
       <cos><property>attitude/phi-rad</property></cos>
      </product>
      <product><value>{VCO_FPS / g:.4f}</value><property>velocities/q-rad_sec</property></product>
     </sum>
    </function>
   </fcs_function>
   <!-- aft stick (elevator-cmd-norm = -u < 0) commands positive C*: NZ_AFT_G u, plus
        STICK_CUBIC_G (u - STICK_KNEE)^3 beyond the knee; forward stick NZ_FWD_G per unit -->
   <fcs_function name="fcs/pitch-cstar-cmd-g">
    <function>
     <ifthen>
      <lt><property>fcs/elevator-cmd-norm</property><value>0</value></lt>
      <sum>
       <product><value>{-NZ_AFT_G}</value><property>fcs/elevator-cmd-norm</property></product>
       <product>
        <value>{STICK_CUBIC_G:.6g}</value>
        <pow>
         <max>
          <value>0</value>
          <sum><product><value>-1</value><property>fcs/elevator-cmd-norm</property></product><value>{-STICK_KNEE}</value></sum>
         </max>
         <value>3</value>
        </pow>
       </product>
      </sum>
      <product><value>{-NZ_FWD_G}</value><property>fcs/elevator-cmd-norm</property></product>
     </ifthen>
    </function>
   </fcs_function>
   <!-- command cap: CSTAR_CAP_MARGIN x the C* of a steady pull, (n - cos(theta) cos(phi)) (1 + Vco/V),
        at n = min(n_lim, qbar S CN(alpha_lim) / W), the g limit or the lift at the alpha limit. It is
        built from slow signals (V, attitude, qbar), so the feed-forward may use it; the exact limiters
        below hold the limits, the cap keeps the command from far overshooting them. -->
   <fcs_function name="fcs/pitch-pullup-factor">
    <function>
     <sum>
      <value>1</value>
      <quotient><value>{VCO_FPS}</value><max><property>velocities/vt-fps</property><value>100</value></max></quotient>
     </sum>
    </function>
   </fcs_function>
   <fcs_function name="fcs/pitch-n-alpha-limit-g">
    <function>
     <quotient>
      <product><value>{cn_at_alpha_limit():.4f}</value><property>aero/qbar-psf</property><property>metrics/Sw-sqft</property></product>
      <property>inertia/weight-lbs</property>
     </quotient>
    </function>
   </fcs_function>
   <fcs_function name="fcs/pitch-cstar-cmd-capped-g">
    <function>
     <min>
      <property>fcs/pitch-cstar-cmd-g</property>
      <product>
       <value>{CSTAR_CAP_MARGIN}</value>
       <property>fcs/pitch-pullup-factor</property>
       <difference>
        <min><value>{N_LIMIT_G}</value><property>fcs/pitch-n-alpha-limit-g</property></min>
        <product>
         <cos><property>attitude/theta-rad</property></cos>
         <cos><property>attitude/phi-rad</property></cos>
        </product>
       </difference>
      </product>
     </min>
    </function>
   </fcs_function>
   <summer name="fcs/pitch-cstar-cmd-error-g">
    <input>fcs/pitch-cstar-cmd-capped-g</input>
    <input>-fcs/pitch-cstar-g</input>
   </summer>
   <!-- g limiter: K_g [(n_lim - Nz) - tau_g dNz/dt], dNz/dt estimated as (qbar S / W) dCN/dalpha(alpha)
        max(0, alpha_dot - GLIM_ADOT_DEADBAND), tau_g = GLIM_TAU_S (qbar / GLIM_TAU_QBAR)^GLIM_TAU_POWER:
        the lead brakes a fast pull before the stabilator's rate limit lets the load factor overshoot;
        the dead band leaves a slow pull (alpha creeping up as the speed bleeds) to the exact term,
        and alpha_dot is zero in any steady manoeuvre, so there the limit holds exactly -->
   <fcs_function name="fcs/pitch-glimit-lead-g">
    <function>
     <quotient>
      <product>
       <value>{GLIM_TAU_S / GLIM_TAU_QBAR**GLIM_TAU_POWER:.6g}</value>
       <pow><property>aero/qbar-psf</property><value>{1.0 + GLIM_TAU_POWER}</value></pow>
       <property>metrics/Sw-sqft</property>
       <max><value>0</value><sum><property>aero/alphadot-rad_sec</property><value>{-GLIM_ADOT_DEADBAND:.5f}</value></sum></max>
{alpha_table(cn_slope, "       ")}
      </product>
      <property>inertia/weight-lbs</property>
     </quotient>
    </function>
   </fcs_function>
   <fcs_function name="fcs/pitch-glimit-error-g">
    <function>
     <product>
      <value>{GLIM_K}</value>
      <difference>
       <value>{N_LIMIT_G}</value>
       <property>accelerations/Nz</property>
       <property>fcs/pitch-glimit-lead-g</property>
      </difference>
     </product>
    </function>
   </fcs_function>
   <!-- alpha limiter: K_a (qbar / QBAR_REF) [(alpha_lim - alpha) - tau_a alpha_dot], K_a ~ qbar as the g
        per rad of alpha, tau_a = ALIM_TAU_S (QBAR_REF / qbar)^ALIM_TAU_POWER (slower airframe, earlier brake) -->
{qbar_schedule("fcs/pitch-alimit-lead-rad", "aero/alphadot-rad_sec", ALIM_TAU_S, ALIM_TAU_POWER)}
   <summer name="fcs/pitch-alimit-rad">
    <input>-aero/alpha-rad</input>
    <input>-fcs/pitch-alimit-lead-rad</input>
    <bias>{math.radians(ALPHA_LIMIT_DEG):.5f}</bias>
   </summer>
{qbar_schedule("fcs/pitch-alimit-error-g", "fcs/pitch-alimit-rad", ALIM_K_G_RAD, -1.0)}
   <!-- the smallest of the three errors drives the PI: one integrator, bumpless hand-over between
        them; near 1 g both limiter errors are large and positive, so small inputs fly the C* loop alone -->
   <fcs_function name="fcs/pitch-cstar-error-g">
    <function>
     <min>
      <property>fcs/pitch-cstar-cmd-error-g</property>
      <property>fcs/pitch-glimit-error-g</property>
      <property>fcs/pitch-alimit-error-g</property>
     </min>
    </function>
   </fcs_function>
{qbar_schedule("fcs/pitch-error-scheduled", "fcs/pitch-cstar-error-g", 1.0, PITCH_ERR_POWER)}
   <!-- the CAS acts once time runs: JSBSim's trim (at t = 0) sees the stabilator datum alone -->
   <switch name="fcs/pitch-cas-active">
    <default value="0"/>
    <test logic="AND" value="1">
     fcs/cas-enable GE 0.5
     simulation/sim-time-sec GT 0
    </test>
   </switch>
   <!-- integrator: reset while inactive (-1), held (1) while the stabilator command is at a stop
        and the error pushes further into it (anti-wind-up; the previous frame's command) -->
   <switch name="fcs/pitch-integrator-trigger">
    <default value="0"/>
    <test value="-1">
     fcs/pitch-cas-active LT 0.5
    </test>
    <test logic="AND" value="1">
     fcs/stab-cmd-rad LE {STAB_MIN + 1e-4:.5f}
     fcs/pitch-error-scheduled GT 0
    </test>
    <test logic="AND" value="1">
     fcs/stab-cmd-rad GE {STAB_MAX - 1e-4:.5f}
     fcs/pitch-error-scheduled LT 0
    </test>
   </switch>
   <pid name="fcs/pitch-cas-pi-rad">
    <input>fcs/pitch-error-scheduled</input>
    <kp>{-PITCH_KP}</kp>
    <ki>{-PITCH_KI}</ki>
    <kd>0</kd>
    <trigger>fcs/pitch-integrator-trigger</trigger>
    <clipto><min>{STAB_MIN:.4f}</min><max>{STAB_MAX:.4f}</max></clipto>
   </pid>
{qbar_schedule("fcs/pitch-q-damping-rad", "velocities/q-rad_sec", PITCH_KQ, PITCH_KQ_POWER)}
   <!-- bare airframe: stick straight to the stabilator, full stick = full travel -->
   <fcs_function name="fcs/pitch-direct-rad">
    <function>
     <product>
      <property>fcs/elevator-cmd-norm</property>
      <ifthen>
       <lt><property>fcs/elevator-cmd-norm</property><value>0</value></lt>
       <value>{-STAB_MIN:.4f}</value>
       <value>{STAB_MAX:.4f}</value>
      </ifthen>
     </product>
    </function>
   </fcs_function>
   <!-- command feed-forward: quickens the response to stick without moving the closed-loop poles -->
   <pure_gain name="fcs/pitch-ff-cmd-g">
    <input>fcs/pitch-cstar-cmd-capped-g</input>
    <gain>1</gain>
    <clipto><min>{-PITCH_FF_MAX_G}</min><max>{PITCH_FF_MAX_G}</max></clipto>
   </pure_gain>
{qbar_schedule("fcs/pitch-feedforward-rad", "fcs/pitch-ff-cmd-g", -PITCH_KFF, PITCH_ERR_POWER)}
   <summer name="fcs/pitch-cas-sum-rad">
    <input>fcs/pitch-cas-pi-rad</input>
    <input>fcs/pitch-q-damping-rad</input>
    <input>fcs/pitch-feedforward-rad</input>
   </summer>
   <switch name="fcs/pitch-augmentation-rad">
    <default value="0"/>
    <test value="fcs/pitch-cas-sum-rad">
     fcs/pitch-cas-active GE 0.5
    </test>
    <test value="fcs/pitch-direct-rad">
     fcs/cas-enable LT 0.5
    </test>
   </switch>
   <!-- trim (pitch-trim-cmd-norm, driven by JSBSim's trim) sets the stabilator datum -->
   <fcs_function name="fcs/stab-cmd-rad">
    <function>
     <sum>
      <product><property>fcs/pitch-trim-cmd-norm</property><value>{-STAB_MIN:.4f}</value></product>
      <property>fcs/pitch-augmentation-rad</property>
     </sum>
    </function>
    <clipto><min>{STAB_MIN:.4f}</min><max>{STAB_MAX:.4f}</max></clipto>
   </fcs_function>
   <actuator name="fcs/stab-actuator">
    <input>fcs/stab-cmd-rad</input>
    <lag>{STAB_LAG_RAD_S}</lag>
    <rate_limit>{math.radians(40.0):.4f}</rate_limit>
    <clipto><min>{STAB_MIN:.4f}</min><max>{STAB_MAX:.4f}</max></clipto>
    <output>fcs/elevator-pos-rad</output>
   </actuator>
  </channel>

  <channel name="Roll CAS">
   <pure_gain name="fcs/roll-rate-cmd-rad_sec">
    <input>fcs/aileron-cmd-norm</input>
    <gain>{ROLL_PMAX:.4f}</gain>
   </pure_gain>
   <!-- feed-forward: the aileron that holds p_cmd against roll damping, -Clp b/2V p / Clda -->
   <fcs_function name="fcs/roll-feedforward-rad">
    <function>
     <product>
      <value>{ROLL_FF}</value>
      <property>aero/bi2vel</property>
      <property>fcs/roll-rate-cmd-rad_sec</property>
     </product>
    </function>
   </fcs_function>
   <summer name="fcs/roll-rate-error-rad_sec">
    <input>fcs/roll-rate-cmd-rad_sec</input>
    <input>-velocities/p-rad_sec</input>
   </summer>
{qbar_schedule("fcs/roll-feedback-rad", "fcs/roll-rate-error-rad_sec", ROLL_KP)}
   <summer name="fcs/roll-cas-rad">
    <input>fcs/roll-feedforward-rad</input>
    <input>fcs/roll-feedback-rad</input>
   </summer>
   <pure_gain name="fcs/roll-direct-rad">
    <input>fcs/aileron-cmd-norm</input>
    <gain>{AIL_MAX:.4f}</gain>
   </pure_gain>
   <switch name="fcs/aileron-cmd-rad">
    <default value="fcs/roll-direct-rad"/>
    <test value="fcs/roll-cas-rad">
     fcs/cas-enable GE 0.5
    </test>
   </switch>
   <actuator name="fcs/aileron-actuator">
    <input>fcs/aileron-cmd-rad</input>
    <lag>30</lag>
    <rate_limit>{math.radians(100.0):.4f}</rate_limit>
    <clipto><min>{-AIL_MAX:.4f}</min><max>{AIL_MAX:.4f}</max></clipto>
    <output>fcs/aileron-pos-rad</output>
   </actuator>
  </channel>

  <channel name="Yaw damper">
   <!-- stability-axis yaw rate r cos(alpha) - p sin(alpha): rolls about the velocity vector are not opposed -->
   <fcs_function name="fcs/yaw-rate-stability-rad_sec">
    <function>
     <difference>
      <product><property>velocities/r-rad_sec</property><cos><property>aero/alpha-rad</property></cos></product>
      <product><property>velocities/p-rad_sec</property><sin><property>aero/alpha-rad</property></sin></product>
     </difference>
    </function>
   </fcs_function>
   <!-- washed-out, tau s / (tau s + 1), so steady turns are not opposed -->
   <lead_lag_filter name="fcs/yaw-rate-washout-rad_sec">
    <input>fcs/yaw-rate-stability-rad_sec</input>
    <c1>{YAW_TAU_S}</c1>
    <c2>0</c2>
    <c3>{YAW_TAU_S}</c3>
    <c4>1</c4>
   </lead_lag_filter>
{qbar_schedule("fcs/yaw-damper-rad", "fcs/yaw-rate-washout-rad_sec", YAW_KR)}
{qbar_schedule("fcs/yaw-beta-feedback-rad", "aero/beta-rad", -YAW_KBETA)}
   <!-- cancels the yaw due to roll rate (Cn_p p b/2V) -->
   <fcs_function name="fcs/yaw-roll-crossfeed-rad">
    <function>
     <product>
      <value>{YAW_KP}</value>
      <property>aero/bi2vel</property>
      <property>velocities/p-rad_sec</property>
     </product>
    </function>
   </fcs_function>
   <summer name="fcs/yaw-augmentation-rad">
    <input>fcs/yaw-damper-rad</input>
    <input>fcs/yaw-beta-feedback-rad</input>
    <input>fcs/yaw-roll-crossfeed-rad</input>
   </summer>
   <switch name="fcs/yaw-damper-switched-rad">
    <default value="0"/>
    <test value="fcs/yaw-augmentation-rad">
     fcs/cas-enable GE 0.5
    </test>
   </switch>
   <!-- JSBSim sign: positive rudder-cmd-norm = trailing edge left = nose left -->
   <fcs_function name="fcs/rudder-cmd-rad">
    <function>
     <sum>
      <product><property>fcs/rudder-cmd-norm</property><value>{RUD_MAX:.4f}</value></product>
      <product><property>fcs/yaw-trim-cmd-norm</property><value>{RUD_MAX:.4f}</value></product>
      <property>fcs/yaw-damper-switched-rad</property>
     </sum>
    </function>
   </fcs_function>
   <actuator name="fcs/rudder-actuator">
    <input>fcs/rudder-cmd-rad</input>
    <lag>30</lag>
    <rate_limit>{math.radians(80.0):.4f}</rate_limit>
    <clipto><min>{-RUD_MAX:.4f}</min><max>{RUD_MAX:.4f}</max></clipto>
    <output>fcs/rudder-pos-rad</output>
   </actuator>
  </channel>

  <channel name="Autothrottle">
   <summer name="ap/airspeed-error-kt">
    <input>ap/airspeed-setpoint-kt</input>
    <input>-velocities/vtrue-kts</input>
   </summer>
   <switch name="ap/autothrottle-trigger">
    <default value="-1"/>
    <test value="0">
     ap/autothrottle-enable GE 0.5
    </test>
   </switch>
   <pid name="ap/autothrottle-pi-norm">
    <input>ap/airspeed-error-kt</input>
    <kp>{AT_KP}</kp>
    <ki>{AT_KI}</ki>
    <kd>0</kd>
    <trigger>ap/autothrottle-trigger</trigger>
    <clipto><min>-1</min><max>1</max></clipto>
   </pid>
   <switch name="ap/autothrottle-norm">
    <default value="0"/>
    <test value="ap/autothrottle-pi-norm">
     ap/autothrottle-enable GE 0.5
    </test>
   </switch>
   <summer name="fcs/throttle-0">
    <input>fcs/throttle-cmd-norm[0]</input>
    <input>ap/autothrottle-norm</input>
    <clipto><min>0</min><max>2</max></clipto>
    <output>fcs/throttle-pos-norm[0]</output>
   </summer>
   <summer name="fcs/throttle-1">
    <input>fcs/throttle-cmd-norm[1]</input>
    <input>ap/autothrottle-norm</input>
    <clipto><min>0</min><max>2</max></clipto>
    <output>fcs/throttle-pos-norm[1]</output>
   </summer>
  </channel>
 </flight_control>"""


def f18_xml() -> str:
    fuel_each = FUEL_LB / 2
    engines = "\n".join(f"""\
  <engine file="F404">
   <feed>0</feed>
   <feed>1</feed>
   <thruster file="direct">
    <location unit="IN"><x>{ENGINE_X_IN}</x><y>{y}</y><z>0</z></location>
    <orient unit="DEG"><roll>0</roll><pitch>0</pitch><yaw>0</yaw></orient>
   </thruster>
  </engine>""" for y in (-ENGINE_Y_IN, ENGINE_Y_IN))
    tanks = "\n".join(f"""\
  <tank type="FUEL">
   <location unit="IN"><x>{CG_X_IN}</x><y>{y}</y><z>0</z></location>
   <capacity unit="LBS">{fuel_each + 500:.0f}</capacity>
   <contents unit="LBS">{fuel_each:.0f}</contents>
  </tank>""" for y in (-10.0, 10.0))
    return f"""<?xml version="1.0"?>
<!-- GENERATED by generate.py from the public data cited in README.md; edit generate.py, not this file. -->
<fdm_config name="F18" version="2.0" release="BETA">
 <fileheader>
  <author>flightsim contributors</author>
  <description>F/A-18-class fighter, clean (gear and flaps up), for flight-simulator motion-cueing studies.
   Geometry and inertia after the NASA F-18 HARV simulation; aerodynamics after the polynomial F/A-18 model
   of Chakraborty, Seiler and Balas (2011) with documented corrections; F404-class engines. Not the
   manufacturer's data. Sources of every number: README.md.</description>
 </fileheader>

 <metrics>
  <wingarea unit="FT2">{S_FT2}</wingarea>
  <wingspan unit="FT">{B_FT}</wingspan>
  <chord unit="FT">{CBAR_FT}</chord>
  <location name="AERORP" unit="IN"><x>{CG_X_IN}</x><y>0</y><z>0</z></location>
  <location name="EYEPOINT" unit="IN"><x>{EYE_X_IN}</x><y>0</y><z>{EYE_Z_IN}</z></location>
  <location name="VRP" unit="IN"><x>{CG_X_IN}</x><y>0</y><z>0</z></location>
 </metrics>

 <mass_balance>
  <ixx unit="SLUG*FT2">{IXX}</ixx>
  <iyy unit="SLUG*FT2">{IYY}</iyy>
  <izz unit="SLUG*FT2">{IZZ}</izz>
  <ixz unit="SLUG*FT2">{IXZ}</ixz>
  <emptywt unit="LBS">{EMPTY_LB}</emptywt>
  <location name="CG" unit="IN"><x>{CG_X_IN}</x><y>0</y><z>0</z></location>
 </mass_balance>

 <!-- clean, gear up: no contact points, so the model also trims at sea level -->
 <ground_reactions>
 </ground_reactions>

 <propulsion>
{engines}
{tanks}
 </propulsion>

{fcs()}

{aerodynamics()}
</fdm_config>
"""


def std_atmosphere(h_ft: float) -> tuple[float, float]:
    """(theta, delta) of the 1976 standard atmosphere, troposphere and lower stratosphere."""
    if h_ft <= 36089.0:
        theta = 1.0 - 6.87559e-6 * h_ft
        return theta, theta**5.25588
    return 0.751865, 0.223361 * math.exp(-(h_ft - 36089.0) / 20806.0)


def lapse(mach: float, h_ft: float, k: float) -> float:
    """Installed-thrust lapse of a low-bypass mixed-flow turbofan (Mattingly eq. 2.54),
    normalised to sea-level static: delta0 for theta0 <= TR, else
    delta0 (1 - k (theta0 - TR) / theta0); k = 3.8 military, 3.5 maximum."""
    theta, delta = std_atmosphere(h_ft)
    ram = 1.0 + 0.2 * mach**2
    theta0, delta0 = theta * ram, delta * ram**3.5
    f = delta0 if theta0 <= THROTTLE_RATIO else delta0 * (1.0 - k * (theta0 - THROTTLE_RATIO) / theta0)
    return max(f, 0.0)


ALTS = [-10000, 0, 10000, 20000, 30000, 40000, 50000]


def thrust_table(name: str, machs, fn) -> str:
    head = "          " + "".join(f"{h:9d}" for h in ALTS)
    rows = "\n".join(f"     {m:4.1f}" + "".join(f"{fn(m, h):9.4f}" for h in ALTS) for m in machs)
    return f"""  <function name="{name}">
   <table>
    <independentVar lookup="row">velocities/mach</independentVar>
    <independentVar lookup="column">atmosphere/density-altitude</independentVar>
    <tableData>
{head}
{rows}
    </tableData>
   </table>
  </function>"""


def engine_xml() -> str:
    machs = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0]
    def idle(m: float, h: float) -> float:
        return max(0.0, 0.05 - 0.06 * m) * std_atmosphere(h)[1]

    def mil(m: float, h: float) -> float:
        return lapse(m, h, 3.8)

    def aug(m: float, h: float) -> float:
        return lapse(m, h, 3.5)

    return f"""<?xml version="1.0"?>
<!-- GENERATED by generate.py; F404-class turbofan, numbers cited in README.md. -->
<turbine_engine name="F404">
  <milthrust>{MIL_LBF}</milthrust>
  <maxthrust>{MAX_LBF}</maxthrust>
  <bypassratio>{BYPASS}</bypassratio>
  <tsfc>{TSFC}</tsfc>
  <atsfc>{ATSFC}</atsfc>
  <idlen1>30.0</idlen1>
  <idlen2>60.0</idlen2>
  <maxn1>100.0</maxn1>
  <maxn2>100.0</maxn2>
  <augmented>1</augmented>
  <augmethod>2</augmethod>
  <injected>0</injected>
{thrust_table("IdleThrust", machs, idle)}
{thrust_table("MilThrust", machs, mil)}
{thrust_table("AugThrust", machs, aug)}
</turbine_engine>
"""


# The thesis's two flight conditions (Section 5.3.2) as JSBSim initialisation
# files, so `JSBSim --root=. --aircraft=f18 --initfile=fc1` runs from a checkout
# (flightsim trims in its own layer: flightsim.aero.fdm).
INIT_FILES = {"fc1": (205.0, 1000.0), "fc2": (440.0, 14000.0)}   # KTAS, ft


def init_xml(ktas: float, alt_ft: float) -> str:
    """A JSBSim ``<initialize>`` file: wings level, heading north, level flight (untrimmed)."""
    return f"""<?xml version="1.0"?>
<!-- generated by generate.py: receiver start of the thesis's formation task -->
<initialize name="f18 {ktas:g} KTAS {alt_ft:g} ft">
  <vt unit="KTS">{ktas:g}</vt>
  <altitude unit="FT">{alt_ft:g}</altitude>
  <latitude unit="DEG">37.2</latitude>
  <longitude unit="DEG">-80.4</longitude>
  <psi unit="DEG">0.0</psi>
  <phi unit="DEG">0.0</phi>
  <gamma unit="DEG">0.0</gamma>
  <running>-1</running>
</initialize>
"""


def main() -> None:
    for name, (ktas, alt_ft) in INIT_FILES.items():
        (HERE / f"{name}.xml").write_text(init_xml(ktas, alt_ft))
    (HERE / "Engines").mkdir(exist_ok=True)
    (HERE / "f18.xml").write_text(f18_xml())
    (HERE / "Engines" / "F404.xml").write_text(engine_xml())
    (HERE / "Engines" / "direct.xml").write_text(
        '<?xml version="1.0"?>\n<!-- thrust computed by the engine itself -->\n<direct name="direct">\n</direct>\n')


if __name__ == "__main__":
    main()
