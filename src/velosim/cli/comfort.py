"""``velosim comfort``: ride comfort after ISO 2631-1:1997.

``weights`` and ``evaluate`` live here; ``ride`` and ``compare`` (the vibration submodel on a
road) are loaded lazily from ``velosim.cli.comfort_ride``.
"""

from __future__ import annotations

import click

from velosim.cli import LazyGroup
from velosim.cli._common import FloatList, Number, echo_json
from velosim.cli._common import read_user_text as _read_text
from velosim.cli._ranges import MAX_FREQUENCY, MAX_RECORD_TIME, MAX_SAMPLE_RATE, MIN_FREQUENCY
from velosim.errors import ParameterError

#: the weightings of ISO 2631-1 Annex A (and Wb of BS 6841); same keys as
#: velosim.comfort.weighting.WEIGHTINGS (checked by the tests), listed here so that --help does
#: not need SciPy.
WEIGHTING_NAMES = ("Wk", "Wd", "Wc", "We", "Wj", "Wf", "Wb", "Wh")

#: below this sample rate the digital weighting is not guaranteed within 1 % up to 80 Hz
_ACCURATE_RATE_HZ = 500.0


@click.group(cls=LazyGroup, lazy_commands={"ride": "velosim.cli.comfort_ride:ride",
                                           "compare": "velosim.cli.comfort_ride:compare"})
def comfort() -> None:
    """Ride comfort after ISO 2631-1: frequency weightings, evaluation of measured or
    simulated acceleration."""


@comfort.command("weights")
@click.option("--weighting", "weighting", type=click.Choice(WEIGHTING_NAMES), default="Wk",
              show_default=True, help="Frequency weighting of ISO 2631-1 Annex A.")
@click.option("--freqs", type=FloatList(MIN_FREQUENCY, MAX_FREQUENCY, "Hz"), default=None,
              help=f"Frequencies in Hz, comma separated, each in [{MIN_FREQUENCY:g}, "
                   f"{MAX_FREQUENCY:g}] [default: nominal one-third-octave mid-band "
                   "frequencies 0.5-80 Hz, 0.02-4 Hz for Wf].")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def weights(weighting: str, freqs, as_json: bool) -> None:
    """Weighting factors |W(f)| of the analytic ISO 2631-1 Annex A definition."""
    import numpy as np

    from velosim.comfort.spectra import third_octave_bands
    from velosim.comfort.weighting import weighting_factor

    if freqs is None:
        lo, hi = (0.02, 4.0) if weighting == "Wf" else (0.5, 80.0)
        freqs = third_octave_bands(lo, hi)[1]
    factors = weighting_factor(weighting, freqs)
    if as_json:
        echo_json({"weighting": weighting, "freqs_hz": freqs, "factors": factors})
        return
    click.echo(f"ISO 2631-1 Annex A weighting {weighting}")
    click.echo(f"{'f [Hz]':>10}  {'|W|':>10}  {'dB':>8}")
    for f, w in zip(freqs, factors, strict=True):
        db = 20.0 * np.log10(w) if w > 0.0 else -np.inf
        click.echo(f"{f:10.4g}  {w:10.4g}  {db:8.2f}")


#: Units of the metrics in ``comfort evaluate --json``.
METRIC_UNITS = {"a_w": "m/s^2", "vdv": "m/s^1.75", "mtvv": "m/s^2", "crest_factor": "1",
                "duration_s": "s", "rate_hz": "Hz", "settle_s": "s",
                "weighting_settling_time_s": "s"}


@comfort.command("evaluate", short_help="Evaluate a measured acceleration record (CSV) after "
                                      "ISO 2631-1: a_w, VDV, MTVV, crest factor, reaction.")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("--column", required=True, help="Header name of the acceleration column (m/s^2).")
@click.option("--rate", type=Number(0.0, MAX_SAMPLE_RATE, min_open=True, what="a sample rate",
                                    unit="Hz"), default=None,
              help="Sample rate in Hz [default: from the time column].")
@click.option("--time-column", default=None,
              help="Header name of the time column [default: a column named time or t, with "
                   "an optional unit s, ms or us].")
@click.option("--weighting", "weighting", type=click.Choice(WEIGHTING_NAMES), default="Wk",
              show_default=True, help="Frequency weighting (Wk: vertical, seated).")
@click.option("--settle", type=Number(0.0, MAX_RECORD_TIME, what="a settling time", unit="s"),
              default=0.0, show_default=True, metavar="SECONDS",
              help="Seconds at the start that are weighted but not evaluated (the weighting "
                   "filter rings when a record starts abruptly: a sine switched on at t = 0 "
                   "reads a crest factor of 1.51, not 1.41; 2.6 s settles Wk to 1 %).")
@click.option("--json", "as_json", is_flag=True, help="Print JSON (the metrics, their units, "
                                                      "the weighting, rate, duration, settle).")
def evaluate_command(file: str, column: str, rate: float | None, time_column: str | None,
                     weighting: str, settle: float, as_json: bool) -> None:
    """Evaluate a measured acceleration record (CSV with a header line) after ISO 2631-1:
    weighted r.m.s. a_w, VDV, MTVV, crest factor and the comfort reaction of Annex C.

    The file is read as every velosim table is (``,``, ``;`` with decimal commas, tabs or
    spaces; quoted headers such as "time, s"). The rate is --rate, or the time column's.
    """
    from velosim.comfort.measured import read_acceleration_record
    from velosim.comfort.metrics import evaluate
    from velosim.comfort.weighting import settling_time, weighting_filter

    record = read_acceleration_record(_read_text(file), column, source=file,
                                      time_column=time_column)
    acc = record.acceleration
    if rate is None:
        if record.rate is None:
            raise ParameterError("--rate", None, "a sample rate in Hz (the file has no time "
                                 "column; or name one with --time-column)")
        rate, rate_from = record.rate, f"time column {record.time_column!r}"
        if not rate <= MAX_SAMPLE_RATE:
            from velosim.errors import DataFileError

            raise DataFileError(file, f"time column {record.time_column!r} gives {rate:g} Hz: "
                                f"expected a sample rate of at most {MAX_SAMPLE_RATE:g} Hz")
    else:
        if record.rate is not None and abs(record.rate - rate) > 1e-3 * rate:
            raise ParameterError("--rate", rate, f"the rate of the time column "
                                 f"{record.time_column!r}, {record.rate:g} Hz (or no --rate)")
        rate_from = "--rate"
    # a rate the weighting cannot have, or a record too short, fails before any warning
    weighting_filter(weighting, rate)
    result = evaluate(acc, rate, weighting, settle=settle)
    if rate < _ACCURATE_RATE_HZ:
        click.echo(f"velosim: warning: rate {rate:g} Hz < {_ACCURATE_RATE_HZ:g} Hz: the digital "
                   "weighting is not guaranteed within 1 % up to 80 Hz", err=True)
    settling = settling_time(weighting, rate)
    if as_json:
        echo_json({"a_w": result.a_w, "vdv": result.vdv, "mtvv": result.mtvv,
                   "crest_factor": result.crest_factor, "reaction": result.reaction,
                   "weighting": weighting, "column": column, "rate_hz": rate,
                   "rate_from": rate_from, "samples": int(acc.size),
                   "duration_s": result.duration, "settle_s": settle,
                   "weighting_settling_time_s": settling, "units": METRIC_UNITS})
        return
    settled = f", first {settle:g} s not evaluated" if settle > 0 else ""
    click.echo(f"{file}: column {column!r}, {acc.size} samples at {rate:g} Hz from "
               f"{rate_from} ({result.duration:.3f} s evaluated{settled}), weighting {weighting}")
    click.echo(f"  a_w          {result.a_w:.4g} m/s^2")
    click.echo(f"  VDV          {result.vdv:.4g} m/s^1.75")
    click.echo(f"  MTVV         {result.mtvv:.4g} m/s^2 (tau = 1 s)")
    click.echo(f"  crest factor {result.crest_factor:.3g}")
    click.echo(f"  reaction     {result.reaction} (ISO 2631-1 Annex C)")
    verdict = ("additional methods needed (MTVV and VDV)" if result.additional_methods_needed
               else "the basic r.m.s. method suffices")
    click.echo(f"  ISO 6.3.3    MTVV/a_w = {result.mtvv_ratio:.3g} (limit 1.5), "
               f"VDV/(a_w T^1/4) = {result.vdv_ratio:.3g} (limit 1.75): {verdict}")
    if settle < settling:
        click.echo(f"  note: the first {settling:.2g} s hold the {weighting} filter's start-up; "
                   f"a record that starts abruptly reads a high MTVV and crest factor there "
                   f"(--settle {settling:.2g} leaves it out)")
