"""``velosim vibration``: modes and frequency response of the vibration submodel (Sec. 2.3)."""

from __future__ import annotations

import click

from velosim.cli import LazyGroup
from velosim.cli._common import Count, Number, check_output_file, echo_json
from velosim.cli._ranges import MAX_FRF_FREQUENCY, MAX_SPEED, MAX_WHEELBASE, MIN_FREQUENCY

#: output names of velosim.vibration.model.OUTPUT_NAMES, listed here so that --help stays light
OUTPUTS = ("frame_z", "seat_z", "handlebar_z", "trunk_z", "trunk_pitch_acc", "frame_pitch",
           "front_force", "rear_force", "frame_heave", "trunk_heave", "seat_force", "arm_force")


#: ``--speed`` of the vibration submodel's commands: riding forwards, within the valid range.
SPEED = Number(0.0, MAX_SPEED, min_open=True, what="a speed", unit="m/s")


def params_options(func):
    """``--params NAME|FILE``, ``--bicycle NAME|FILE`` and ``--wheelbase M`` options."""
    func = click.option("--wheelbase", type=Number(0.0, MAX_WHEELBASE, min_open=True,
                                                   what="a wheelbase", unit="m"),
                        default=None,
                        help="Wheelbase in m (moves the front contact; overrides --bicycle; "
                             "longer than the parameter set's frame centre xc).")(func)
    func = click.option("--bicycle", default=None, metavar="NAME|FILE",
                        help="Take the wheelbase from this bicycle (built-in name or file).")(func)
    func = click.option("--params", "params_name", default="he2005", show_default=True,
                        metavar="NAME|FILE",
                        help="Vibration parameter set: built-in name or TOML file.")(func)
    return func


def resolve_params(params_name: str, bicycle: str | None, wheelbase: float | None):
    """The vibration parameters with the wheelbase of the bicycle in use."""
    from velosim.vibration import load_vibration_params

    params = load_vibration_params(params_name)
    if wheelbase is None and bicycle is not None:
        from velosim.params.registry import load_bicycle

        wheelbase = load_bicycle(bicycle).w
    if wheelbase is not None:
        params = params.for_wheelbase(wheelbase)
    return params


def check_plot_path(path: str | None) -> str | None:
    """Reject, before any computation, a plot path that cannot be written.

    The format comes from the extension (Matplotlib's Agg formats: png, pdf, svg, ...); the
    file's directory must exist and be writable (``check_output_file``). Raises
    ParameterError (one line, exit code 2) otherwise.
    """
    if path is None:
        return None
    from pathlib import Path

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from velosim.errors import ParameterError

    formats = sorted(FigureCanvasAgg.get_supported_filetypes())
    if Path(path).suffix.lower().lstrip(".") not in formats:
        raise ParameterError("--plot", path, "a file name ending in ." + ", .".join(formats))
    return check_output_file(path, "--plot")


def plot_option(help_text: str):
    """``--plot FILE`` whose format and directory are checked when the command line is read."""
    return click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
                        callback=lambda ctx, param, value: check_plot_path(value),
                        help=help_text)


def _save_figure(fig, path: str) -> None:
    """Write a figure atomically (``velosim.store.atomic``); a failed write is one line."""
    from velosim.errors import DataFileError
    from velosim.report.comfort_plot import FIGURE_DPI
    from velosim.store.atomic import atomic_path

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=FIGURE_DPI)
    except OSError as exc:
        raise DataFileError(path, f"cannot write the plot ({exc.strerror or exc})") from None


@click.group(cls=LazyGroup)
def vibration() -> None:
    """The 4-DOF vibration submodel: natural modes and frequency response."""


@vibration.command("modes")
@params_options
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def modes_cmd(params_name: str, bicycle: str | None, wheelbase: float | None,
              as_json: bool) -> None:
    """Natural frequencies, damping ratios and mode shapes over [Zc, Zb, beta, theta]."""
    from velosim.vibration import COORDINATES, modes

    params = resolve_params(params_name, bicycle, wheelbase)
    m = modes(params)
    shapes = m.real_shapes()
    if as_json:
        echo_json({
            "frequencies_hz": m.frequencies_hz,
            "damping_ratios": m.damping_ratios,
            "modes": [dict(zip(COORDINATES, shapes[:, i], strict=True))
                      for i in range(shapes.shape[1])],
        })
        return
    click.echo(f"Vibration modes of {params.name} (wheelbase {params.w:g} m); shapes in m "
               "and rad, 1 on the coordinate with most kinetic energy")
    click.echo(f"{'f_n [Hz]':>9} {'zeta':>7}  {'mode':<13}"
               + "".join(f"{c:>9}" for c in COORDINATES))
    for i, label in enumerate(m.labels):
        click.echo(f"{m.frequencies_hz[i]:9.3f} {m.damping_ratios[i]:7.3f}  {label:<13}"
                   + "".join(f"{v:9.3f}" for v in shapes[:, i]))


@vibration.command("frf")
@click.option("--speed", type=SPEED, required=True, help="Riding speed in m/s.")
@click.option("--output", "output", type=click.Choice(OUTPUTS), default="seat_z",
              show_default=True, metavar="NAME",
              help="Output whose response to road elevation is shown: "
                   + ", ".join(OUTPUTS) + ".")
@click.option("--fmin", type=Number(MIN_FREQUENCY, MAX_FRF_FREQUENCY, max_open=True,
                                    what="a frequency", unit="Hz"),
              default=0.5, show_default=True,
              help="Lowest frequency, Hz (> 0: the frequencies are log-spaced).")
@click.option("--fmax", type=Number(MIN_FREQUENCY, MAX_FRF_FREQUENCY, min_open=True,
                                    what="a frequency", unit="Hz"),
              default=50.0, show_default=True, help="Top frequency, Hz (above --fmin).")
@click.option("--points", type=Count(2, 100_000, what="a number of frequencies"), default=400,
              show_default=True, help="Number of log-spaced frequencies from --fmin to --fmax.")
@params_options
@plot_option("Write a magnitude/phase plot, log-log (format from the extension: .png, .svg, "
             ".pdf).")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (every frequency, and the "
                                                      "peaks of |G|).")
def frf_cmd(speed: float, output: str, fmin: float, fmax: float, points: int,
            params_name: str, bicycle: str | None, wheelbase: float | None,
            plot_path: str | None, as_json: bool) -> None:
    """Frequency response from road elevation to an output at a speed (wheelbase delay w/v).

    The frequencies are log-spaced, as the field plots transmissibility; the table shows about
    25 of them and every peak of |G| (located to 0.01 % by a finer search around each local
    maximum of the grid), so that no resonance falls between two rows.
    """
    import numpy as np

    from velosim.errors import ParameterError
    from velosim.vibration import frequency_response, modes

    if not fmax > fmin:
        raise ParameterError("--fmax", fmax, f"a frequency above --fmin {fmin:g} Hz")
    params = resolve_params(params_name, bicycle, wheelbase)
    freqs = np.geomspace(fmin, fmax, points)
    fr = frequency_response(params, freqs, speed, outputs=output)
    mag = fr.magnitude(output)
    phase = np.degrees(fr.phase(output))
    peaks = _peaks(params, freqs, mag, speed, output)
    natural = modes(params).frequencies_hz
    if plot_path:
        _plot_frf(freqs, mag, phase, natural, peaks, output, fr.units[output], speed, params.w,
                  plot_path)
    if as_json:
        echo_json({"output": output, "unit": fr.units[output], "speed": speed,
                   "wheelbase": params.w, "freqs_hz": freqs, "magnitude": mag,
                   "phase_deg": phase,
                   "peaks": [{"freq_hz": f, "magnitude": g, "phase_deg": ph}
                             for f, g, ph in peaks],
                   "natural_frequencies_hz": natural})
        return
    click.echo(f"Response of {output} to road elevation at {speed:g} m/s "
               f"(wheelbase {params.w:g} m, unit {fr.units[output]})")
    click.echo(f"{'f [Hz]':>9} {'|G|':>12} {'phase [deg]':>12}")
    rows = [(f, g, ph, "") for f, g, ph in
            zip(freqs[::max(1, points // 25)], mag[::max(1, points // 25)],
                phase[::max(1, points // 25)], strict=True)]
    rows += [(f, g, ph, "  peak") for f, g, ph in peaks]
    for f, g, ph, note in sorted(rows, key=lambda r: r[0]):
        click.echo(f"{f:9.3f} {g:12.5g} {ph:12.2f}{note}")
    if plot_path:
        click.echo(f"plot written to {plot_path}")


def _peaks(params, freqs, mag, speed: float, output: str) -> list[tuple[float, float, float]]:
    """Each interior local maximum of |G| on the grid, refined on a grid 100x finer around it:
    (frequency Hz, |G|, phase deg)."""
    import numpy as np

    from velosim.vibration import frequency_response

    out = []
    for k in np.flatnonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1:
        fine = np.geomspace(freqs[k - 1], freqs[k + 1], 201)
        fr = frequency_response(params, fine, speed, outputs=output)
        m = fr.magnitude(output)
        j = int(np.argmax(m))
        out.append((float(fine[j]), float(m[j]), float(np.degrees(fr.phase(output)[j]))))
    return out


def _plot_frf(freqs, mag, phase, natural, peaks, output, unit, speed, w, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5.5))
    ax1.loglog(freqs, mag, color="C0")
    if peaks:
        ax1.plot([p[0] for p in peaks], [p[1] for p in peaks], "v", color="C3", ms=5,
                 label="peaks of |G|")
        ax1.legend(fontsize=8, loc="lower right")
    for fn in natural:
        ax1.axvline(fn, color="0.6", ls=":", lw=1)
        ax2.axvline(fn, color="0.6", ls=":", lw=1)
    ax1.set_ylabel(f"|G| [{unit}]")
    ax1.set_title(f"Road elevation -> {output} at {speed:g} m/s (wheelbase {w:g} m); "
                  "dotted: natural frequencies", fontsize=9)
    ax1.grid(True, which="both", lw=0.3)
    ax2.semilogx(freqs, phase, color="C1")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    ax2.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    _save_figure(fig, path)
    plt.close(fig)
