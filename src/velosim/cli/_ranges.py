"""The documented ranges of the command line's numeric options, in one place.

Each bound is the library's own (named beside it; tests/test_cli_ranges.py holds them equal),
written out here so that reading the options, and ``--help``, import neither NumPy nor the
model. Where the library has no bound the range is a generous physical one, said why.
"""

from __future__ import annotations

#: Largest |speed| of the model's valid range, m/s (``velosim.model.limits.MAX_SPEED``).
MAX_SPEED = 40.0

#: Largest wheelbase of a plausible bicycle, m (``velosim.params.validation.PLAUSIBLE["w"]``).
MAX_WHEELBASE = 20.0

#: Shortest and longest sample spacing of a road profile, m (``velosim.road.profile``
#: ``MIN_SPACING``, ``MAX_SPACING``), and the longest road, m (``MAX_LENGTH``): a base length
#: or a section longer than the longest road averages or rates nothing more.
MIN_SPACING = 1e-6
MAX_SPACING = 100.0
MAX_ROAD_LENGTH = 1e6

#: Frequencies of a frequency response or a weighting table, Hz: ISO 8041's weightings are
#: specified from 0.1 Hz (Wf from 0.02) to 1,250 Hz (Wh); 1 mHz to 10 kHz holds every band
#: of every weighting with decades to spare.
MIN_FREQUENCY = 1e-3
MAX_FREQUENCY = 1e4

#: The vibration submodel's frequency response, Hz: its modes lie at 1-20 Hz and a road
#: profile sampled every 1 cm excites at most 2 kHz at 40 m/s.
MAX_FRF_FREQUENCY = 2000.0

#: Highest sample rate of a measured acceleration record, Hz (accelerometers for hand-arm
#: vibration sample at up to some 50 kHz; the weighting filters lose precision far above).
MAX_SAMPLE_RATE = 1e5

#: Longest evaluated ride of ``comfort ride``, s: 10^6 samples at its 1 kHz, as a scenario's
#: output (``velosim.scenario.ride.MAX_OUTPUT_SAMPLES`` / ``velosim.vibration.ride.SAMPLE_RATE``).
MAX_COMFORT_DURATION = 1000.0

#: Longest measured record a ``--settle`` time can leave out, s
#: (``velosim.scenario.recorded.MAX_RECORD_TIME``, a day).
MAX_RECORD_TIME = 86_400.0

#: Largest road gradient, degrees (exclusive: a vertical road has no rolling bicycle).
MAX_GRADE_DEG = 90.0
