"""The flight as a MAVLink vehicle, so a ground station (QGroundControl, MAVProxy) shows it.

System 1 has two components on one link:

- the receiver aircraft (component 1, ``MAV_COMP_ID_AUTOPILOT1``, a fixed wing):
  ``HEARTBEAT``, ``ATTITUDE``, ``GLOBAL_POSITION_INT``, ``VFR_HUD`` (IAS from
  the calibrated airspeed), ``HIGHRES_IMU`` (the pilot station's specific
  force and the body rates) and ``HIL_STATE_QUATERNION`` (the whole state in
  one message, what simulators send);
- the motion base (component 154, ``MAV_COMP_ID_GIMBAL``): ``HEARTBEAT``,
  ``ATTITUDE`` (its measured cab attitude) and ``ATTITUDE_TARGET`` (the
  commanded one).

:meth:`Telemetry.send` takes one frame's plain values (units in the names) and
is called at the telemetry rate (``every`` frames); heartbeats go out once a
second of flight time. Times are the flight's (``time_boot_ms`` = t_s), so a
flight run faster than real time streams faster too. A send never stops the
flight: UDP to a peer that is not there is dropped (pymavlink ignores the
socket errors).
"""

from __future__ import annotations

import math

from cueing.constants import D2R
from flightsim.errors import FlightsimError
from flightsim.mavlink import G0_MPS2, M_PER_FT, MPS_PER_KT
from flightsim.mavlink.platform import BASE_COMPONENT, SYSTEM_ID, _connection, _euler_to_quat, check_url

AIRCRAFT_COMPONENT = 1       # MAV_COMP_ID_AUTOPILOT1
IMU_ALL = 0x3F               # HIGHRES_IMU fields_updated: x, y, z accel and gyro
INT16 = 32767


def _i16(x: float) -> int:
    return max(-INT16, min(INT16, int(round(x))))


class Telemetry:
    """A MAVLink stream of the flight to ``url`` (``udpout:HOST:PORT``) at ``rate_hz``."""

    def __init__(self, url: str, rate_hz: float, dt_s: float):
        check_url(url, ("udpout",), "--mavlink")
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise FlightsimError(f"--mavlink-rate-hz: must be positive, got {rate_hz:g}")
        cueing_hz = 1.0 / dt_s
        if rate_hz > cueing_hz:
            raise FlightsimError(f"--mavlink-rate-hz {rate_hz:g}: above the frame rate {cueing_hz:g} Hz")
        from pymavlink.dialects.v20 import common as mavlink

        self.every = max(1, int(round(cueing_hz / rate_hz)))
        self.rate_hz = cueing_hz / self.every
        self.conn = _connection(url, AIRCRAFT_COMPONENT)
        self.ac = self.conn.mav
        self.base = mavlink.MAVLink(self.conn, srcSystem=SYSTEM_ID, srcComponent=BASE_COMPONENT)
        self._ml = mavlink
        self._next_hb_s = 0.0
        self.alt0_ft = None
        self.sent = 0

    def send(self, t_s, lat_deg, lon_deg, alt_ft, phi_deg, theta_deg, psi_deg, p_dps, q_dps, r_dps,
             kcas, ktas, vn_fps, ve_fps, hdot_fps, ax_fps2, ay_fps2, az_fps2, throttle,
             theta_cmd_deg, phi_cmd_deg, psi_cmd_deg, theta_meas_deg, phi_meas_deg, psi_meas_deg) -> None:
        """One frame's messages (see the module doc); angles deg, rates deg/s, speeds kt and ft/s."""
        ml, ac, base = self._ml, self.ac, self.base
        ms = int(round(t_s * 1000.0))
        us = int(round(t_s * 1e6))
        if t_s >= self._next_hb_s:
            ac.heartbeat_send(ml.MAV_TYPE_FIXED_WING, ml.MAV_AUTOPILOT_GENERIC,
                              ml.MAV_MODE_FLAG_SAFETY_ARMED | ml.MAV_MODE_FLAG_HIL_ENABLED, 0, ml.MAV_STATE_ACTIVE)
            base.heartbeat_send(ml.MAV_TYPE_GIMBAL, ml.MAV_AUTOPILOT_INVALID, 0, 0, ml.MAV_STATE_ACTIVE)
            self._next_hb_s = t_s + 1.0
        if self.alt0_ft is None:
            self.alt0_ft = alt_ft
        roll, pitch, yaw = phi_deg * D2R, theta_deg * D2R, psi_deg * D2R
        p, q, r = p_dps * D2R, q_dps * D2R, r_dps * D2R
        lat, lon = int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7))
        vx, vy, vz = vn_fps * M_PER_FT * 100.0, ve_fps * M_PER_FT * 100.0, -hdot_fps * M_PER_FT * 100.0
        hdg_deg = psi_deg % 360.0
        ias, tas = kcas * MPS_PER_KT, ktas * MPS_PER_KT
        ac.attitude_send(ms, roll, pitch, yaw, p, q, r)
        ac.global_position_int_send(ms, lat, lon, int(round(alt_ft * M_PER_FT * 1000.0)),
                                    int(round((alt_ft - self.alt0_ft) * M_PER_FT * 1000.0)),
                                    _i16(vx), _i16(vy), _i16(vz), int(round(hdg_deg * 100.0)) % 36000)
        ac.vfr_hud_send(ias, math.hypot(vn_fps, ve_fps) * M_PER_FT, int(round(hdg_deg)) % 360,
                        int(round(100.0 * min(max(throttle, 0.0), 1.0))), alt_ft * M_PER_FT, hdot_fps * M_PER_FT)
        ax, ay, az = ax_fps2 * M_PER_FT, ay_fps2 * M_PER_FT, az_fps2 * M_PER_FT
        ac.highres_imu_send(us, ax, ay, az, p, q, r, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, IMU_ALL)
        ac.hil_state_quaternion_send(us, _euler_to_quat(roll, pitch, yaw), p, q, r, lat, lon,
                                     int(round(alt_ft * M_PER_FT * 1000.0)), _i16(vx), _i16(vy), _i16(vz),
                                     max(0, min(65535, int(round(ias * 100.0)))),
                                     max(0, min(65535, int(round(tas * 100.0)))),
                                     _i16(ax / G0_MPS2 * 1000.0), _i16(ay / G0_MPS2 * 1000.0),
                                     _i16(az / G0_MPS2 * 1000.0))
        base.attitude_send(ms, phi_meas_deg * D2R, theta_meas_deg * D2R, psi_meas_deg * D2R, 0.0, 0.0, 0.0)
        base.attitude_target_send(ms, 1 | 2 | 4 | 64, _euler_to_quat(phi_cmd_deg * D2R, theta_cmd_deg * D2R,
                                                                    psi_cmd_deg * D2R), 0.0, 0.0, 0.0, 0.0)
        self.sent += 1

    def close(self) -> None:
        self.conn.close()


class FlightTelemetry:
    """The frame loop's telemetry observer (``Flight.run(telemetry=...)``): one frame's
    arrays (pilot station, row, configuration 0's outputs and plant) onto :meth:`Telemetry.send`.

    Ground velocity is the change of position between two telemetry frames in the
    flight's local frame (``frame.ned_ft``); the first frame takes the true airspeed
    along the heading.
    """

    def __init__(self, telemetry: Telemetry, frame):
        from cueing.layout import OUTPUT_NAMES
        from flightsim.aero.fdm import KTS_TO_FPS
        from flightsim.fly.loop import AIRCRAFT_STATE, PILOT_CONTROLS, PILOT_STATION, PLANT_FEEDBACK, ROW_SLICES

        self.tel = telemetry
        self.every = telemetry.every
        self.frame = frame
        a = ROW_SLICES["/aircraft/state"].start
        self.ac = {name: a + i for i, name in enumerate(AIRCRAFT_STATE)}
        self.thr = ROW_SLICES["/pilot/controls"].start + PILOT_CONTROLS.index("throttle")
        self.st = {name: i for i, name in enumerate(PILOT_STATION)}
        self.cmd = [OUTPUT_NAMES.index(n) for n in ("theta_cmd_deg", "phi_cmd_deg", "psi_cmd_deg")]
        self.meas = [PLANT_FEEDBACK.index(n) for n in ("theta_meas_deg", "phi_meas_deg", "psi_meas_deg")]
        self.kts_to_fps = KTS_TO_FPS
        self._prev = None

    def __call__(self, t_s, station, row, cueing, plant) -> None:
        ac, st = self.ac, self.st
        lat, lon, alt = row[ac["lat_deg"]], row[ac["lon_deg"]], row[ac["alt_ft"]]
        n_ft, e_ft, _ = self.frame.ned_ft(lat * D2R, lon * D2R, alt)
        if self._prev is None:
            v = row[ac["ktas"]] * self.kts_to_fps
            vn, ve = v * math.cos(row[ac["psi_deg"]] * D2R), v * math.sin(row[ac["psi_deg"]] * D2R)
        else:
            t0, n0, e0 = self._prev
            vn, ve = (n_ft - n0) / (t_s - t0), (e_ft - e0) / (t_s - t0)
        self._prev = (t_s, n_ft, e_ft)
        c, m = self.cmd, self.meas
        self.tel.send(float(t_s), lat, lon, alt, row[ac["phi_deg"]], row[ac["theta_deg"]], row[ac["psi_deg"]],
                      station[st["p_dps"]], row[ac["q_dps"]], row[ac["r_dps"]], row[ac["kcas"]], row[ac["ktas"]],
                      vn, ve, row[ac["hdot_fps"]], station[st["ax_fps2"]], station[st["ay_fps2"]],
                      station[st["az_fps2"]], row[self.thr], cueing[c[0]], cueing[c[1]], cueing[c[2]],
                      plant[m[0]], plant[m[1]], plant[m[2]])
