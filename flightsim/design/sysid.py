"""System identification of the pitch accelerometer path (thesis Sections 3.3 and 3.4).

The thesis drove the servo cards with band-limited random noise (0.1-25 Hz),
averaged the spectra on a signal analyser and fitted a transfer function to the
Bode plot by eye (App. B, FR2TF.m). Here:

1. excitation: Gaussian noise, flat between the band edges and zero outside
   (shaped in the frequency domain, so the band is exact), scaled to an RMS in
   command volts; a plant model is stepped frame by frame with it
   (``cueing.plant.plant_step``), or a recorded table supplies command and
   accelerometer columns;
2. estimate (eq. 3.1): H1(f) = sum X* Y / sum X* X with Welch averaging
   (``scipy.signal.csd`` / ``welch``, Hann window, 50 % overlap) and the
   coherence gamma^2 = |Gxy|^2 / (Gxx Gyy) (``scipy.signal.coherence``);
3. fit: H(s) = N(s)/D(s) by coherence-weighted least squares in the
   frequency domain, Sanathanan-Koerner iterations started from Levy's
   linearisation (see :func:`fit_rational`); the order is given or chosen by
   an information criterion (see :func:`choose_order`).

scipy's spectral estimators are used (well kept, the field's standard); the
rational fit is a small linear least-squares problem written here because
neither scipy nor python-control offers a weighted frequency-domain fit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from flightsim.errors import FlightsimError

BAND_HZ = (0.1, 25.0)  # thesis Sec. 3.3: "a selected frequency range of 0.1 to 25 Hz in one sweep"
COHERENCE_MIN = 0.6  # thesis Sec. 3.3: coherence "values greater than 0.6 are generally acceptable"
COHERENCE_CAP = 0.99  # weights treat gamma^2 above this as this: a 1 % floor on the estimate's error
MIN_BINS_PER_PARAMETER = 2  # usable frequency bins needed per fitted coefficient
MAX_DEN_ORDER = 6  # largest denominator order the automatic choice tries
SK_ITERATIONS = 40
SK_RTOL = 1e-10


@dataclasses.dataclass(frozen=True)
class FrequencyResponse:
    """H1 estimate on the Welch grid: ``f_hz``, complex ``h``, ``coherence``; ``n_averages`` segments."""

    f_hz: np.ndarray
    h: np.ndarray
    coherence: np.ndarray
    n_averages: int


@dataclasses.dataclass(frozen=True)
class Fit:
    """A fitted H(s) = num(s)/den(s), descending powers of s, ``den`` monic."""

    num: np.ndarray
    den: np.ndarray
    cost: float  # sum of the weights times |H_fit - H1|^2 over the usable bins
    origin_zeros: int = 0  # numerator coefficients held at 0: zeros fixed at s = 0

    @property
    def n_parameters(self) -> int:
        return len(self.num) + len(self.den) - 1 - self.origin_zeros

    @property
    def poles(self) -> np.ndarray:
        return np.roots(self.den)

    def response(self, w_rad_s: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(w_rad_s)
        return np.polyval(self.num, s) / np.polyval(self.den, s)


@dataclasses.dataclass(frozen=True)
class Identification:
    """Everything one identification produced: the data, the fit and how it was chosen."""

    response: FrequencyResponse
    band_hz: tuple[float, float]
    usable: np.ndarray  # bool per bin: inside the band and coherence >= COHERENCE_MIN
    fit: Fit
    criterion: str
    candidates: list[dict]  # order choice: {"num_order", "den_order", "cost", "score"}
    dt_s: float
    delay_frames: float


def check_band(band_hz: tuple[float, float], dt_s: float) -> tuple[float, float]:
    """The band (Hz) if 0 < low < high <= Nyquist of the ``dt_s`` record, else a ``FlightsimError``."""
    lo, hi = band_hz
    if not 0.0 < lo < hi or not np.isfinite(hi):
        raise FlightsimError(f"--band {lo:g},{hi:g}: need 0 < low < high (Hz)")
    nyquist = 0.5 / dt_s
    if hi > nyquist:
        raise FlightsimError(f"--band {lo:g},{hi:g}: upper edge above the Nyquist frequency {nyquist:.4g} Hz "
                             f"of the {1.0 / dt_s:.4g} Hz record")
    return lo, hi


def band_noise(n: int, dt_s: float, band_hz: tuple[float, float], rms: float, seed: int) -> np.ndarray:
    """Gaussian noise of RMS ``rms``, flat between the band edges and zero outside.

    White Gaussian samples are transformed (rfft), the bins outside the band
    zeroed, and the result transformed back and scaled: a stationary Gaussian
    sequence whose spectrum is exactly the band.
    """
    lo, hi = check_band(band_hz, dt_s)
    white = np.random.default_rng(seed).standard_normal(n)
    spec = np.fft.rfft(white)
    f = np.fft.rfftfreq(n, dt_s)
    outside = (f < lo) | (f > hi)
    if np.all(outside):
        raise FlightsimError(f"--band {lo:g},{hi:g}: narrower than the {1.0 / (n * dt_s):.3g} Hz resolution "
                             "of the excitation; widen it or lengthen --duration-s")
    spec[outside] = 0.0
    x = np.fft.irfft(spec, n)
    return x * (rms / np.sqrt(np.mean(x * x)))


@dataclasses.dataclass(frozen=True)
class Excitation:
    """A plant run: command and accelerometer volts per frame, and how hard the servo was driven."""

    pitch_cmd_v: np.ndarray
    accel_meas_v: np.ndarray
    theta_deg: np.ndarray
    rate_limited_frames: int
    travel_limited_frames: int


def excite_plant(plant_cfg, pitch_cmd_v: np.ndarray, dt_s: float) -> Excitation:
    """Step a plant model with ``pitch_cmd_v`` (held over each frame), roll and yaw at neutral.

    Sample k of the outputs is the plant's output at the end of frame k. Frames
    where the pitch servo sits on its rate limit or a travel stop are counted:
    there the plant is not the linear system being identified.
    """
    from cueing.plant import (N_OUT, OUT_ACCEL_MEAS_V, S_THETA_DEG, S_THETA_DOT_DPS, build_plant, plant_output,
                              plant_step)

    plant = build_plant(plant_cfg, dt_s)
    pp, ps = plant.params, plant.initial_state()
    out = np.zeros(N_OUT)
    plant_output(pp, ps, 0, out)
    n = pitch_cmd_v.shape[0]
    accel = np.empty(n)
    theta = np.empty(n)
    rate = np.empty(n)
    for k in range(n):
        plant_step(pp, ps, pitch_cmd_v[k], 0.0, 0.0, k, out)
        accel[k] = out[OUT_ACCEL_MEAS_V]
        theta[k] = ps[S_THETA_DEG]
        rate[k] = ps[S_THETA_DOT_DPS]
    rate_max = plant_cfg.pitch_rate_max_dps * (1.0 - 1e-9)
    on_stop = (theta >= plant_cfg.pitch_max_deg) | (theta <= plant_cfg.pitch_min_deg)
    return Excitation(pitch_cmd_v, accel, theta, int(np.count_nonzero(np.abs(rate) >= rate_max)),
                      int(np.count_nonzero(on_stop)))


def check_segments(n: int, dt_s: float, segment_s: float) -> int:
    """Samples per Welch segment, if ``n`` samples at ``dt_s`` hold two segments of at least 16; else an error."""
    nperseg = int(round(segment_s * (1.0 / dt_s)))
    if nperseg < 16:
        raise FlightsimError(f"--segment-s {segment_s:g}: only {nperseg} samples per segment at "
                             f"{1.0 / dt_s:.4g} Hz; give a longer segment")
    if n < 2 * nperseg:
        raise FlightsimError(f"the record ({n * dt_s:.4g} s) is shorter than two {segment_s:g} s "
                             f"segments: nothing to average; record longer or shorten --segment-s")
    return nperseg


def frequency_response(u: np.ndarray, y: np.ndarray, dt_s: float, segment_s: float) -> FrequencyResponse:
    """H1 = Gxy / Gxx (eq. 3.1) and the coherence by Welch averaging (Hann, 50 % overlap).

    ``scipy.signal.csd(u, y)`` averages conj(X) Y over the segments, exactly the
    sum of X* Y of eq. 3.1; the segment mean is removed (the accelerometer's
    offset and 1 g carry no dynamics).
    """
    import scipy.signal

    fs = 1.0 / dt_s
    nperseg = check_segments(u.shape[0], dt_s, segment_s)
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2, detrend="constant")
    f, gxx = scipy.signal.welch(u, **kw)
    _, gxy = scipy.signal.csd(u, y, **kw)
    _, coh = scipy.signal.coherence(u, y, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(gxx > 0.0, gxy / gxx, np.nan)
    n_avg = 1 + (u.shape[0] - nperseg) // (nperseg - nperseg // 2)
    return FrequencyResponse(f, h, np.nan_to_num(coh), n_avg)


def coherence_weights(h: np.ndarray, coherence: np.ndarray, n_averages: int) -> np.ndarray:
    """Inverse variance of the H1 estimate: n gamma^2 / ((1 - gamma^2) |H|^2).

    The random error of H1 from n averages has E|dH|^2 ~ (1 - gamma^2) |H|^2 / (gamma^2 n)
    (Bendat & Piersol), so these weights make the fit a relative (log-like)
    fit that trusts coherent bins most; gamma^2 is capped at COHERENCE_CAP.
    """
    g2 = np.minimum(coherence, COHERENCE_CAP)
    return n_averages * g2 / ((1.0 - g2) * np.abs(h) ** 2)


def fit_rational(w_rad_s: np.ndarray, h: np.ndarray, weights: np.ndarray, num_order: int, den_order: int,
                 origin_zeros: int = 0) -> Fit:
    """Weighted least-squares fit of H(s) = N(s)/D(s), D monic of degree ``den_order``.

    ``origin_zeros`` = k fixes N(s) = s^k N'(s): k zeros exactly at the origin
    (an accelerometer on a position-commanded servo has s^2; the thesis's
    H_xy has s), which a free fit only approximates.

    Levy's linearisation minimises sum W |N - H D|^2 (linear in the coefficients);
    Sanathanan-Koerner iterations divide each term by the previous |D|^2, so that at
    convergence the minimised quantity is sum W |N/D - H|^2 weighted as wanted.
    Frequencies are scaled by the largest one (s = w0 x) to keep the powers of x
    near 1. Each iteration solves the real and imaginary parts stacked, by lstsq.
    """
    w0 = float(np.max(w_rad_s))
    x = 1j * w_rad_s / w0
    m, n, k0 = num_order, den_order, origin_zeros
    # columns: b_k0..b_m (x^i), a_0..a_{n-1} (-H x^i); right side H x^n
    basis_num = np.stack([x**i for i in range(k0, m + 1)], axis=1)
    basis_den = np.stack([-h * x**i for i in range(n)], axis=1) if n else np.zeros((x.size, 0))
    a_mat = np.concatenate([basis_num, basis_den], axis=1)
    rhs = h * x**n
    sw = np.sqrt(weights)
    d_prev = np.ones_like(x)
    coef = None
    for _ in range(SK_ITERATIONS):
        r = sw / np.abs(d_prev)
        a_w = a_mat * r[:, None]
        b_w = rhs * r
        a_real = np.concatenate([a_w.real, a_w.imag])
        b_real = np.concatenate([b_w.real, b_w.imag])
        scale = np.linalg.norm(a_real, axis=0)
        scale[scale == 0.0] = 1.0
        new, *_ = np.linalg.lstsq(a_real / scale, b_real, rcond=None)
        new = new / scale
        a_asc = np.concatenate([new[m + 1 - k0:], [1.0]])
        d_prev = np.polyval(a_asc[::-1], x)
        if coef is not None and np.max(np.abs(new - coef)) <= SK_RTOL * max(1.0, np.max(np.abs(new))):
            coef = new
            break
        coef = new
    b_asc = np.concatenate([np.zeros(k0), coef[:m + 1 - k0]])
    a_asc = np.concatenate([coef[m + 1 - k0:], [1.0]])
    # back to s: x^i = s^i / w0^i; multiply through by w0^n for a monic D(s)
    num = np.array([b_asc[i] * w0 ** (n - i) for i in range(m, -1, -1)])
    den = np.array([a_asc[i] * w0 ** (n - i) for i in range(n, -1, -1)])
    fit = Fit(num, den, 0.0, k0)
    cost = float(np.sum(weights * np.abs(fit.response(w_rad_s) - h) ** 2))
    return Fit(num, den, cost, k0)


CRITERION = ("lowest J + p: J = sum of n gamma^2/((1-gamma^2)|H|^2) |H_fit - H1|^2 over the usable bins "
             "(a chi-square of the complex H1 errors), p = number of fitted coefficients (Akaike); "
             f"den order 1..{MAX_DEN_ORDER}, num order (zeros held at 0)..den order")


def choose_order(w_rad_s, h, weights, den_orders=None, origin_zeros: int = 0) -> tuple[Fit, list[dict]]:
    """Fit every proper (num_order <= den_order) candidate and keep the lowest J + p.

    With the inverse-variance weights of :func:`coherence_weights`, J is about
    the number of bins for a right model and the Gaussian -2 log likelihood is
    2 J, so J + p is Akaike's criterion / 2: an extra coefficient must lower J by
    more than one to be kept. Candidates with an unstable pole are skipped
    (the plants identified here are stable; a right-half-plane pole is a fit to noise).
    """
    den_orders = den_orders or range(max(1, origin_zeros), MAX_DEN_ORDER + 1)
    best, table = None, []
    for n in den_orders:
        for m in range(origin_zeros, n + 1):
            if (m + 1 - origin_zeros + n) * MIN_BINS_PER_PARAMETER > w_rad_s.size:
                continue
            fit = fit_rational(w_rad_s, h, weights, m, n, origin_zeros)
            stable = bool(np.all(fit.poles.real < 0.0))
            score = fit.cost + fit.n_parameters
            table.append({"num_order": m, "den_order": n, "cost": fit.cost, "score": score, "stable": stable})
            if stable and np.isfinite(score) and (best is None or score < best[0]):
                best = (score, fit)
    if best is None:
        raise FlightsimError("no stable rational model of order 1 to "
                             f"{max(den_orders)} fits the coherent band; give --order explicitly")
    return best[1], table


def identify(u: np.ndarray, y: np.ndarray, dt_s: float, band_hz: tuple[float, float] = BAND_HZ,
             segment_s: float = 10.0, den_order: int | None = None, num_order: int | None = None,
             delay_frames: float = 0.0, origin_zeros: int = 0) -> Identification:
    """H1 and coherence of (u, y), then the fitted transfer function (given or chosen order).

    ``delay_frames`` removes a known sampling delay: H is taken as
    H1 exp(-j w delay_frames dt). For a plant model stepped here it is 0.5
    (the command is held over the frame and the output sampled at its end, so
    the samples see the continuous system half a frame early).
    ``origin_zeros``: zeros held at s = 0 (see :func:`fit_rational`).
    Errors (``FlightsimError``): a band with too few coherent bins to fit.
    """
    if not 0 <= origin_zeros <= MAX_DEN_ORDER:
        raise FlightsimError(f"--origin-zeros {origin_zeros}: must be 0 to {MAX_DEN_ORDER}")
    lo, hi = check_band(band_hz, dt_s)
    for name, arr in (("command", u), ("response", y)):
        if not np.all(np.isfinite(arr)):
            raise FlightsimError(f"the {name} signal has non-finite samples")
        if np.ptp(arr) == 0.0:
            raise FlightsimError(f"the {name} signal is constant: nothing to identify")
    fr = frequency_response(u, y, dt_s, segment_s)
    w = 2.0 * np.pi * fr.f_hz
    h = fr.h * np.exp(-1j * w * delay_frames * dt_s)
    in_band = (fr.f_hz >= lo) & (fr.f_hz <= hi) & np.isfinite(h) & (np.abs(fr.h) > 0.0)
    usable = in_band & (fr.coherence >= COHERENCE_MIN)
    n_in, n_use = int(np.count_nonzero(in_band)), int(np.count_nonzero(usable))
    if n_in == 0:
        raise FlightsimError(f"no frequency bin of the {segment_s:g} s segments lies in {lo:g}-{hi:g} Hz; "
                             "widen --band or lengthen --segment-s")
    need = MIN_BINS_PER_PARAMETER * ((num_order if num_order is not None else 0) + 1 + (den_order or 1))
    if n_use < max(need, MIN_BINS_PER_PARAMETER * 2):
        raise FlightsimError(
            f"incoherent data: only {n_use} of {n_in} frequency bins in {lo:g}-{hi:g} Hz have coherence >= "
            f"{COHERENCE_MIN} (median {np.median(fr.coherence[in_band]):.2f}); no fit. Raise the excitation "
            "amplitude, record longer, or narrow --band to where the response is coherent")
    wu, hu = w[usable], h[usable]
    weights = coherence_weights(hu, fr.coherence[usable], fr.n_averages)
    if den_order is not None:
        m = den_order if num_order is None else num_order
        if not origin_zeros <= m <= den_order:
            raise FlightsimError(f"--num-order {m}: must be between --origin-zeros {origin_zeros} and --order "
                                 f"{den_order} (a proper model)")
        fit = fit_rational(wu, hu, weights, m, den_order, origin_zeros)
        criterion = f"given: num order {m}, den order {den_order}"
        table = [{"num_order": m, "den_order": den_order, "cost": fit.cost, "score": fit.cost + fit.n_parameters,
                  "stable": bool(np.all(fit.poles.real < 0.0))}]
    else:
        fit, table = choose_order(wu, hu, weights, origin_zeros=origin_zeros)
        criterion = CRITERION
    return Identification(fr, (lo, hi), usable, fit, criterion, table, dt_s, delay_frames)


def modes(poles: np.ndarray) -> list[dict]:
    """Each real pole and each complex pair (upper half shown) with its wn (rad/s) and zeta."""
    out = []
    for p in sorted(poles, key=lambda p: (abs(p), -p.imag)):
        if p.imag < -1e-9 * max(abs(p), 1.0):
            continue
        wn = abs(p)
        out.append({"re": float(p.real), "im": float(max(p.imag, 0.0)), "wn_rad_s": float(wn),
                    "zeta": float(-p.real / wn) if wn > 0.0 else float("nan")})
    return out


def relative_error(ident: Identification) -> float:
    """RMS of |H_fit/H1 - 1| over the usable bins."""
    w = 2.0 * np.pi * ident.response.f_hz[ident.usable]
    h = ident.response.h[ident.usable] * np.exp(-1j * w * ident.delay_frames * ident.dt_s)
    return float(np.sqrt(np.mean(np.abs(ident.fit.response(w) / h - 1.0) ** 2)))


def polynomial_text(coefs: np.ndarray, var: str = "s") -> str:
    """Descending coefficients as ``a s^2 + b s + c`` (4 significant figures, zero terms left out)."""
    n = len(coefs) - 1
    terms = []
    for i, c in enumerate(coefs):
        p = n - i
        if c == 0.0:
            continue
        mag = f"{abs(c):.4g}"
        body = mag if p == 0 else (f"{'' if mag == '1' else mag + ' '}{var}" + (f"^{p}" if p > 1 else ""))
        terms.append(("-" if c < 0 else "+", body))
    if not terms:
        return "0"
    text = ("-" if terms[0][0] == "-" else "") + terms[0][1]
    return text + "".join(f" {sign} {body}" for sign, body in terms[1:])


def plant_assignments(fit: Fit) -> list[str]:
    """The fit as ``--set`` assignments of the "lti" plant model."""
    fmt = lambda c: ", ".join(repr(float(v)) for v in c)  # noqa: E731
    return ["plant.model=lti", f"plant.lti_num=[{fmt(fit.num)}]", f"plant.lti_den=[{fmt(fit.den)}]"]


def plant_toml(fit: Fit, source: str) -> str:
    """A configuration file (``--config FILE.toml``) whose plant is the fitted "lti" model.

    Only the ``[plant]`` table is set; every other setting keeps the defaults
    (add ``base = "PRESET"`` to put the plant under a preset). The model is the
    dynamic part, pitch command volts -> accelerometer volts (docs/plant.md, "lti").
    """
    import tomli_w

    head = (f"# Pitch accelerometer path identified by `flightsim sysid` from {source}.\n"
            "# Use: flightsim replay fc1 --config THIS.toml, or the --set lines of `flightsim sysid --json`.\n")
    body = tomli_w.dumps({"plant": {"model": "lti", "lti_num": [float(v) for v in fit.num],
                                    "lti_den": [float(v) for v in fit.den]}})
    return head + body


def bode_plot(ident: Identification, file, title: str, true_tf=None) -> None:
    """Magnitude (dB), phase (deg) and coherence against rad/s, data and fit (Figs. 3.1, 3.7)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fr = ident.response
    sel = (fr.f_hz >= ident.band_hz[0]) & (fr.f_hz <= ident.band_hz[1])
    w = 2.0 * np.pi * fr.f_hz[sel]
    h = fr.h[sel] * np.exp(-1j * w * ident.delay_frames * ident.dt_s)
    wf = np.geomspace(w[0], w[-1], 400)
    hf = ident.fit.response(wf)
    fig, (ax_m, ax_p, ax_c) = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True,
                                           gridspec_kw={"height_ratios": [3, 2, 1.3]})
    ax_m.semilogx(w, 20 * np.log10(np.abs(h)), "k", lw=0.9, label="data (H1)")
    ax_m.semilogx(wf, 20 * np.log10(np.abs(hf)), "r--", lw=1.3, label="fit")
    ax_p.semilogx(w, np.degrees(np.angle(h)), "k", lw=0.9)
    ax_p.semilogx(wf, np.degrees(np.angle(hf)), "r--", lw=1.3)
    if true_tf is not None:
        ht = np.polyval(true_tf[0], 1j * wf) / np.polyval(true_tf[1], 1j * wf)
        ax_m.semilogx(wf, 20 * np.log10(np.abs(ht)), color="tab:blue", lw=0.8, ls=":", label="model's own H(s)")
        ax_p.semilogx(wf, np.degrees(np.angle(ht)), color="tab:blue", lw=0.8, ls=":")
    ax_c.semilogx(w, fr.coherence[sel], "k", lw=0.9)
    ax_c.axhline(COHERENCE_MIN, color="gray", ls=":", lw=0.8)
    ax_m.set_ylabel("magnitude (dB, V/V)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_ylim(-185, 185)
    ax_p.set_yticks([-180, -90, 0, 90, 180])
    ax_c.set_ylabel("coherence")
    ax_c.set_ylim(0, 1.05)
    ax_c.set_xlabel("frequency (rad/s)")
    for ax in (ax_m, ax_p, ax_c):
        ax.grid(True, which="both", lw=0.3)
    ax_m.legend(loc="lower left", fontsize=8)
    ax_m.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(file, dpi=110, format="png")
    plt.close(fig)
