"""Every limit on a size that drives memory or time, in one place, each with its unit and its reason.

A foundation module: it imports nothing, and every stage may read it. Each check reads its limit from here
when it runs (``_limits.NAME``), so that the whole set is documented once (docs/reliability.md lists every
constant; a test checks that) and a test may lower one. A request over a limit is refused before anything
is allocated, with one line naming the key or argument, the value and the limit.
"""

from __future__ import annotations

__all__ = [
    "MAX_ABS_TIME",
    "MAX_ADAPTIVE_DISTURBANCE_PERIODS",
    "MAX_ADAPTIVE_EVALUATIONS",
    "MAX_ANFIS_RULES",
    "MAX_AXIS_POINTS",
    "MAX_DESIGN_ENTRIES",
    "MAX_EPOCHS",
    "MAX_GA_TARGETS",
    "MAX_GENERATIONS",
    "MAX_IK_TARGETS",
    "MAX_LINKS",
    "MAX_MODEL_BYTES",
    "MAX_POPSIZE",
    "MAX_RATE",
    "MAX_RUNS",
    "MAX_RUN_BYTES",
    "MAX_SAMPLES",
    "MAX_SCENARIO_BYTES",
    "MAX_STEPS",
    "MAX_STUDY_BYTES",
    "MAX_TARGETS_BYTES",
    "MAX_TRAINING_SAMPLES",
    "MIN_SAMPLES_PER_CONSEQUENT",
    "MIN_STEPS_PER_DISTURBANCE_PERIOD",
]

# --- models: fingers and scenario files -------------------------------------------------------------------

#: Links (joints) per finger [count]. The symbolic derivation of the dynamics grows faster than exponentially
#: with the links: 5 links take about 3 s to derive and 7 s more to generate and compile, 8 links 32 s,
#: 12 links more than 23 GB. Five covers the fingers of the five-finger and anatomical hands.
MAX_LINKS = 5

#: Bytes of a scenario file [bytes]. The paper's scenario is 8 kB; a file is read whole before parsing, so an
#: endless one (a device, a FIFO) must be cut off.
MAX_SCENARIO_BYTES = 2**20

#: Largest |time| of a scenario [s]: beyond it the cubic's time matrix (eq. 5) loses all precision.
MAX_ABS_TIME = 1e6

#: Output samples of one run [count]. Each sample holds about 12n + 4 floats on the SciPy route.
MAX_SAMPLES = 10_000_000

#: Control rate [Hz]. The compiled engine takes at least one RK4 step per control sample.
MAX_RATE = 1e6

# --- simulation --------------------------------------------------------------------------------------------

#: RK4 steps of one compiled run [count]; its grid then holds 4e6 stage times (32 MB).
MAX_STEPS = 2_000_000

#: Memory one run may need, estimated before anything is allocated [bytes]: the compiled engine's stage grid
#: and output arrays, or the SciPy route's output samples.
MAX_RUN_BYTES = 2 * 2**30

#: Evaluations of the closed loop's right-hand side by the adaptive SciPy route [count], about 3 minutes at
#: 80 us each. The paper's runs take 12 000 to 32 000; a run that needs more stops and says so in its result.
MAX_ADAPTIVE_EVALUATIONS = 2_000_000

#: Periods of a sinusoidal disturbance over the horizon that the adaptive SciPy route accepts [count]. DOP853
#: resolves every period with about 150 evaluations (12 ms): 2000 periods add about 25 s (100 Hz over the
#: paper's 20 s); 1000 Hz over 20 s would take more than 4 minutes.
MAX_ADAPTIVE_DISTURBANCE_PERIODS = 2000

#: RK4 steps per period of a sinusoidal disturbance, at least [count]: with fewer the fixed-step engine does not
#: resolve it (at one step per period a 1000 Hz disturbance is sampled at the same phase and vanishes). Ten
#: steps bound RK4's error on the sine to about 1e-3 of its amplitude; at the default 1 ms step, 100 Hz.
MIN_STEPS_PER_DISTURBANCE_PERIOD = 10

# --- learning: ANFIS --------------------------------------------------------------------------------------

#: Rules of one ANFIS network [count]; the design matrix has m x R x (d + 1) entries.
MAX_ANFIS_RULES = 4096

#: Training samples of the ANFIS inverse kinematics, ``ik.anfis.n_train`` [count].
MAX_TRAINING_SAMPLES = 1_000_000

#: Entries of an ANFIS design matrix, m samples x R rules x (d + 1) [count]: 160 MB of float64, and training
#: holds about four arrays of that size at once (firing strengths, design, its least-squares copy, gradients).
MAX_DESIGN_ENTRIES = 20_000_000

#: Training samples per consequent parameter of an ANFIS inverse-kinematics network, at least [count]: with
#: fewer samples than the R x (d + 1) consequents, least squares interpolates them exactly (training RMSE 0)
#: and says nothing of the map between them; twice as many leaves as many residuals as parameters.
MIN_SAMPLES_PER_CONSEQUENT = 2

#: Epochs of ANFIS hybrid learning, ``ik.anfis.epochs`` [count].
MAX_EPOCHS = 10_000

#: Bytes of an ANFIS model file, and of the arrays it declares once decompressed [bytes]. A trained model of
#: the inverse kinematics is about 10 kB.
MAX_MODEL_BYTES = 64 * 2**20

# --- differential evolution (``ik.ga``, ``controllers.pid_ga``) --------------------------------------------------

#: Population size multiplier of differential evolution, ``popsize`` [count]: the population holds
#: popsize x parameters members, each evaluated every generation.
MAX_POPSIZE = 1000

#: Generations of differential evolution, ``maxiter`` [count].
MAX_GENERATIONS = 10_000

# --- inverse kinematics of many targets (``smarthand ik --targets``, ``smarthand ik-benchmark``) ----------------

#: Targets of one ``ik --targets`` file, and held-out targets per finger of ``ik-benchmark --n-targets``
#: [count]. Newton's method takes about 1 ms a target on the index finger: 100 000 take about 2 minutes.
MAX_IK_TARGETS = 100_000

#: Targets the genetic algorithm solves at once (``ik --method ga``, ``ik-benchmark --ga-targets``) [count]:
#: about 0.05 s a target, so 1000 take about a minute per finger.
MAX_GA_TARGETS = 1000

#: Bytes of an ``ik --targets`` file [bytes]: 100 000 rows of two 17-digit numbers take about 4 MB.
MAX_TARGETS_BYTES = 16 * 2**20

# --- analysis: robustness studies and sweeps ----------------------------------------------------------------------

#: Closed loops of one study or sweep [count]: about 5 ms each on one core for the paper's 20 s motion, so a
#: million take hours.
MAX_RUNS = 1_000_000

#: Values of one sweep axis (``--x``, ``--y``) [count].
MAX_AXIS_POINTS = 1000

#: Memory one study or sweep may need for its runs and its table, estimated from runs x joints before any run
#: is built [bytes].
MAX_STUDY_BYTES = 2 * 2**30
