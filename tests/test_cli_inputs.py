"""Issue 19, item 5: inputs that were accepted and should not be, each refused before the work in one
line naming the option and the value (exit 2), or handled."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from cueing.config import SafetyConfig
from cueing.constants import ACCEL_JUMP_MAX_FPS2, ACCEL_MAX_FPS2, G_FPS2, QBAR_MAX_PSF
from flightsim.cli import main
from flightsim.cli.common import InputEnvelope, check_overrides
from flightsim.errors import FlightsimError
from maneuvers.frames import level_flight
from maneuvers.generators import Override, Sine, Step
from maneuvers.io import HistoryStream


def _line(capsys) -> str:
    cap = capsys.readouterr()
    assert "Traceback" not in cap.out + cap.err
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flightsim: error: "), cap.err
    return lines[0]


def _forbid(monkeypatch, target: str) -> None:
    def work(*args, **kwargs):
        raise AssertionError(f"{target} ran before the arguments were checked")

    monkeypatch.setattr(target, work)


# ---------------------------------------------------------------- one envelope for maneuver and replay --mangen

def test_the_signal_maneuver_refuses_replay_refuses_too(tmp_path, monkeypatch, capsys):
    _forbid(monkeypatch, "flightsim.replay.Replay")
    spec = "az_fps2+=doublet:amplitude=3000:width_s=0.5:start_s=10"
    assert main(["replay", "fc1", "--mangen", spec]) == 2
    line = _line(capsys)
    assert f"--mangen '{spec}'" in line and "envelope" in line and f"{ACCEL_MAX_FPS2:g} ft/s^2 (20 g)" in line
    out = tmp_path / "m.csv"
    assert main(["maneuver", "doublet", "-p", "amplitude=3000", "-p", "width_s=0.5", "-p", "start_s=10",
                 "--out", str(out)]) == 2
    assert "envelope" in _line(capsys) and not out.exists()


def _stream(seconds=10.0, chunk_frames=50):
    return HistoryStream.from_table(level_flight(seconds), chunk_frames)


def test_a_jump_is_caught_across_the_pieces_a_replay_streams():
    stream = _stream()
    t_boundary = float(level_flight(10.0)["t_s"][100])  # frame 100 starts the third 50-frame piece
    over = Override("az_fps2", Step(1.01 * ACCEL_JUMP_MAX_FPS2, start_s=t_boundary), "add")
    with pytest.raises(FlightsimError, match=rf"changes by .* in one frame at t = {t_boundary:g} s"):
        check_overrides(stream, [over], ["spec"], [SafetyConfig()])
    at_bound = Override("az_fps2", Step(ACCEL_JUMP_MAX_FPS2, start_s=t_boundary), "add")
    check_overrides(stream, [at_bound], ["spec"], [SafetyConfig()])  # the bound itself is allowed


def test_the_bounds_are_the_tightest_of_the_configurations_safety():
    # level flight a_z = -g plus a sine of 60 ft/s^2: its least value -g - 60 = -92.2 ft/s^2
    over = Override("az_fps2", Sine(60.0, 0.2), "add")
    check_overrides(_stream(), [over], ["spec"], [SafetyConfig()])
    check_overrides(_stream(), [over], ["spec"], [SafetyConfig(accel_max_fps2=93.0)])
    t = level_flight(10.0)["t_s"]
    k = int(np.argmax(-G_FPS2 + 60.0 * np.sin(2.0 * np.pi * 0.2 * t) < -92.0))  # the first sample beyond
    with pytest.raises(FlightsimError, match=rf"reaches -92\.\d+ at t = {t[k]:g} s.*\|az\| <= 92 ft/s\^2"):
        check_overrides(_stream(), [over], ["spec"], [SafetyConfig(), SafetyConfig(accel_max_fps2=92.0)])
    env = InputEnvelope("qbar_psf", [SafetyConfig(qbar_min_psf=50.0), SafetyConfig(qbar_max_psf=800.0)])
    assert (env.low, env.high) == (50.0, 800.0)


def test_a_mangen_starting_after_the_history_is_refused():
    over = Override("az_fps2", Step(1.0, start_s=11.0), "add")
    with pytest.raises(FlightsimError, match=r"--mangen 'spec': start_s=11: .* after the history ends"):
        check_overrides(_stream(), [over], ["spec"], [SafetyConfig()])


# ---------------------------------------------------------------- content above the Nyquist frequency

@pytest.mark.parametrize("params, rate_hz, refused", [
    (["amplitude=1", "f0_hz=1", "f1_hz=29.9", "duration_s=10"], 60, False),
    (["amplitude=1", "f0_hz=1", "f1_hz=30", "duration_s=10"], 60, True),     # Nyquist itself: samples of 0
    (["amplitude=1", "f0_hz=1", "f1_hz=100", "duration_s=10"], 60, True),
    (["amplitude=1", "f0_hz=1", "f1_hz=100", "duration_s=10"], 240, False),
])
def test_a_chirp_past_the_nyquist_frequency_is_refused(tmp_path, capsys, params, rate_hz, refused):
    out = tmp_path / "c.csv"
    argv = ["maneuver", "chirp", *sum((["-p", p] for p in params), []), "--rate-hz", str(rate_hz),
            "--duration-s", "12", "--out", str(out)]
    assert main(argv) == (2 if refused else 0)
    if refused:
        line = _line(capsys)
        assert "-p f1_hz" in line and f"Nyquist frequency {rate_hz / 2:g} Hz" in line and "alias" in line
        assert not out.exists()


def test_replay_refuses_a_sine_or_a_component_past_the_nyquist_frequency(monkeypatch, capsys):
    _forbid(monkeypatch, "flightsim.replay.Replay")
    for spec, word in (("az_fps2+=sine:amplitude=1:freq_hz=45", "freq_hz"),
                       ("p_dps+=sum_of_sines:amplitudes=1,1:freqs_hz=1,31", "freqs_hz: 31 Hz")):
        assert main(["replay", "fc1", "--mangen", spec]) == 2
        line = _line(capsys)
        assert f"--mangen '{spec}'" in line and word in line and "Nyquist frequency 30 Hz" in line


def test_a_scenario_mangen_past_the_nyquist_frequency_is_refused(tmp_path):
    from cueing.errors import ConfigError
    from flightsim.fly.scenario import load_scenario

    path = tmp_path / "m.toml"
    chirp = '[[mangen]]\nchannel = "az_fps2"\nkind = "chirp"\namplitude = 1\nf0_hz = 1\nduration_s = 5\n'
    path.write_text(chirp + "f1_hz = 31\n")
    with pytest.raises(ConfigError, match=r"mangen\[0\]\.f1_hz: 31 Hz .* Nyquist frequency 30 Hz"):
        load_scenario(str(path))
    path.write_text(chirp + "f1_hz = 29\n")
    assert load_scenario(str(path)).mangen[0].kind == "chirp"
    path.write_text(chirp + "f1_hz = 31\n[rates]\ncueing_hz = 120\n")  # 60 Hz Nyquist at 120 Hz frames
    assert load_scenario(str(path)).rates.cueing_hz == 120.0


# ---------------------------------------------------------------- omct, scenarios, schedule, platform, sysid

@pytest.mark.parametrize("qbar", ["1e9", "-1", f"{QBAR_MAX_PSF * 1.001:g}", "nan"])
def test_omct_refuses_a_qbar_outside_the_input_envelope(monkeypatch, capsys, qbar):
    _forbid(monkeypatch, "flightsim.fidelity.omct.run_omct")
    assert main(["omct", "--qbar", qbar]) == 2
    line = _line(capsys)
    assert "--qbar" in line and "envelope" in line and f"{QBAR_MAX_PSF:g} psf" in line


def test_omct_takes_the_envelope_of_its_configuration(monkeypatch, capsys):
    class Ran(Exception):
        pass

    def run(cfg, tests, qbar_psf):
        raise Ran(qbar_psf)

    monkeypatch.setattr("flightsim.fidelity.omct.run_omct", run)
    with pytest.raises(Ran):
        main(["omct", "--qbar", "4000", "--set", "safety.qbar_max_psf=5000"])


def test_a_scenario_below_sea_level_is_refused(tmp_path):
    from cueing.errors import ConfigError
    from flightsim.fly.scenario import load_scenario

    path = tmp_path / "low.toml"
    path.write_text("[receiver]\nalt_ft = -500\n")
    with pytest.raises(ConfigError, match=r"receiver\.alt_ft: must lie in \[0, 60000\]"):
        load_scenario(str(path))
    path.write_text("[tanker]\nalt_ft = 100\n[formation]\nbelow_ft = 150\n")
    with pytest.raises(ConfigError, match=r"formation\.below_ft: .*below sea level"):
        load_scenario(str(path))
    path.write_text("[receiver]\nalt_ft = 0\n")
    assert load_scenario(str(path)).receiver.alt_ft == 0.0


def test_fly_duration_shorter_than_the_settling_names_duration(monkeypatch, capsys):
    _forbid(monkeypatch, "flightsim.fly.loop.Flight")
    assert main(["fly", "fc1", "--duration", "3", "--no-plot"]) == 2
    line = _line(capsys)
    assert line.startswith("flightsim: error: --duration 3: ") and "settle_s = 3 s" in line
    assert main(["fly", "fc1", "--duration", "-1", "--no-plot"]) == 2
    assert "--duration -1: must lie in (0, 36000] s (at most 10 hours), got -1.0" in _line(capsys)


def test_a_schedule_that_turns_negative_inside_the_envelope_is_refused(tmp_path, capsys):
    out = tmp_path / "s.toml"
    # the thesis's gains swapped: the line through (134, 0.6), (411, 2.5) crosses 0 at 134 - 0.6 / (1.9 / 277) psf
    assert main(["schedule", "--anchor", "134:0.6", "--anchor", "411:2.5", "--exact", "--out", str(out)]) == 2
    line = _line(capsys)
    assert "--anchor 134:0.6 --anchor 411:2.5" in line and f"{134 - 0.6 * 277 / 1.9:.4g} psf" in line
    assert not out.exists()
    # rising, but positive down to 0 psf: g(0) = 2.5 - 134 * 0.1 / 277 > 0
    assert main(["schedule", "--anchor", "134:2.5", "--anchor", "411:2.6", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert f"wrote {out}" in cap.out and cap.err == ""


def test_a_port_outside_the_udp_range_says_so():
    from flightsim.mavlink.platform import check_url

    for url in ("udpin:127.0.0.1:99999", "udpin:127.0.0.1:0"):
        with pytest.raises(FlightsimError, match=r"port \d+ is outside 1 to 65535"):
            check_url(url, ("udpin",), "--listen")
    check_url("udpin:127.0.0.1:65535", ("udpin",), "--listen")


def test_the_platform_says_how_to_stop_it_when_ctrl_c_is_ignored():
    from flightsim.cli.platform import _how_to_stop

    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        assert f"kill {os.getpid()}" in _how_to_stop()
    finally:
        signal.signal(signal.SIGINT, old)
    assert _how_to_stop() == "Ctrl-C stops it"


@pytest.mark.parametrize("args, word", [
    (["--origin-zeros", "9"], "--origin-zeros 9: must be 0 to 6"),
    (["--order", "2", "--origin-zeros", "3"], "--origin-zeros 3: must be 0 to 2"),
    (["--order", "2", "--num-order", "3"], "--num-order 3"),
    (["--segment-s", "0.001"], "--segment-s 0.001"),
    (["--duration-s", "5"], "shorter than two 10 s segments"),
])
def test_sysid_checks_its_arguments_before_the_excitation(monkeypatch, capsys, args, word):
    _forbid(monkeypatch, "flightsim.design.sysid.excite_plant")
    assert main(["sysid", *args]) == 2
    assert word in _line(capsys)


def test_presets_say_which_rating_is_best(capsys):
    assert main(["presets"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "1 = excellent, the best" in head and "5 = extremely poor" in head


def test_a_signal_after_the_run_is_over_does_not_kill_the_program():
    """The window a sweep leaves as the interpreter shuts down: the outputs are complete, the signal ignored."""
    code = ("import os, signal, sys\n"
            "sys.argv = ['flightsim', 'presets']\n"
            "from flightsim.cli import main\n"
            "status = main()\n"
            "os.kill(os.getpid(), signal.SIGINT)\n"
            "os.kill(os.getpid(), signal.SIGTERM)\n"
            "sys.exit(status)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
