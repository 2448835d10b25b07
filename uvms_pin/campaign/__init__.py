"""Robustness campaigns: Monte Carlo over disturbances and model uncertainty.

A campaign runs one base scenario many times, each *sample* with its own
disturbance, water current, plant-parameter errors and initial offset, and
reports how every controller holds up: median, 95th percentile and worst
end-effector RMSE per axis, peak voltage, and the share of runs that diverged
or exceeded an error threshold.

Every sample draws its parameters from its own random stream, derived from the
campaign seed and the sample index alone (``SeedSequence(seed).spawn(N)[i]``,
which is ``SeedSequence(seed, spawn_key=(i,))``), and each parameter from its
own sub-stream, so a sample's parameters never depend on the number of
workers, on the order in which samples finish, on the sample count or on which
other parameters are sampled.

Model uncertainty perturbs the *plant* only: the controllers of every sample
are those of the base scenario, built once per worker from its nominal model,
and never see the sampled masses, coefficients or motor constants.

Samples run on this machine's cores (a process pool, :mod:`~.pool`) or on a
Dask ``distributed`` cluster. Each finished sample is written atomically to
``out/samples/NNNNN.json`` as it completes, so an interrupted campaign keeps
what it finished and ``resume=True`` computes only the missing samples. Pool
workers never outlive the process that started them, however it ends
(Ctrl-C, ``SIGTERM``, ``kill -9``); a worker that dies (an out-of-memory kill,
a crash) costs only the sample it was running, which is run again (``retries``,
default 2) and then recorded as an error with the reason, while the rest of
the campaign completes. Resuming needs only what decides a sample's result
unchanged (:attr:`Campaign.fingerprint`): the name, the sample count and
``threshold_mm`` may change; a sample file that is damaged or incomplete stops
``resume`` with a :class:`~uvms_pin.errors.CampaignError` naming it.

A campaign file (TOML)::

    [campaign]
    name = "paper_robustness"
    seed = 20261214
    samples = 200
    controllers = ["PD", "NN", "NN-NFTSM"]   # default: every controller of the scenario
    threshold_mm = 10.0                      # a run fails when |RMSE (x, y, z)| > 10 mm

    [scenario]
    file = "paper"                           # or a scenario TOML, relative to this file (the base run)
    [scenario.overrides]                     # fixed changes to the base scenario
    "simulation.duration" = 10.0

    [disturbance]                            # one pulse per sample, replacing the base one
    magnitude = { uniform = [50.0, 400.0] }  # N m
    start = { uniform = [1.0, 8.0] }         # s
    duration = { uniform = [0.05, 0.3] }     # s
    joint = { choice = ["joint1", "joint2", "joint3"] }   # by name

    [current]
    speed = { uniform = [0.0, 0.5] }         # m/s, horizontal
    heading = { uniform = [0.0, 360.0] }     # deg from +x towards +y

    [uncertainty]                            # +- percent, plant only
    link_masses = 20
    Cdn = 30
    Ca = 30
    motor_R = 10
    motor_L = 10

    [initial]
    offset = { uniform = [-0.02, 0.02] }     # rad, each joint

A value is a distribution: a plain value (fixed), ``{ uniform = [low, high] }``,
``{ normal = [mean, std] }`` (optionally with ``low`` and ``high``: truncated),
``{ choice = [a, b, ...] }``, ``{ fixed = value }`` or ``{ percent = p }`` (a
factor uniform in ``[1 - p/100, 1 + p/100]``). In ``[uncertainty]`` a plain
number ``p`` means ``+- p %``. Per-joint quantities (``link_masses``,
``motor_R``, ``motor_L``, ``initial.offset``) take one distribution, drawn
independently for every joint, or a list of one per joint. Joints are named
in files, records and messages (``"joint2"``); in Python a 0-based index
works too.

A sample's run is the base :class:`~uvms_pin.config.RunSpec` changed by
:func:`dataclasses.replace` (:func:`~uvms_pin.campaign.perturb.sample_spec`),
built in the worker with :func:`~uvms_pin.config.build_plant`.

The same campaign in Python::

    from uvms_pin.campaign import Campaign, Choice, Uniform, run_campaign
    c = Campaign(samples=200, seed=20261214,
                 disturbance={"magnitude": Uniform(50, 400), "start": Uniform(1, 8),
                              "duration": Uniform(0.05, 0.3), "joint": Choice((0, 1, 2))},   # 0-based
                 current={"speed": Uniform(0, 0.5), "heading": Uniform(0, 360)},
                 uncertainty={"link_masses": 20, "Cdn": 30, "Ca": 30, "motor_R": 10, "motor_L": 10},
                 initial={"offset": Uniform(-0.02, 0.02)})
    result = run_campaign(c, out="out/robustness")     # all cores; scheduler="tcp://host:8786" for Dask
    print(result.table())

The output folder holds ``summary.txt`` and ``summary.json`` (per controller:
runs, diverged, errors, over the threshold, and median / 95th percentile /
worst RMSE per axis and of the norm, in mm, and of the peak voltage),
``samples.csv`` (one row per sample: index, seed, status, every sampled
parameter, each controller's status, RMSE and peak voltage),
``failures.json`` (every sample with a diverged or failed run, with its seed,
parameters and message; and the samples still missing), ``rmse_boxplot.png``,
``campaign.json`` (the campaign and its resolved base scenario) and
``samples/NNNNN.json`` (one record per sample, as it finished).

The package, by layer: :mod:`~.sampling` (distributions, seeds),
:mod:`~.spec` (the campaign and its samples), :mod:`~.worker` (one sample),
:mod:`~.pool` (the local process pool), :mod:`~.executors` (in this process,
the pool, Dask), :mod:`~.stats`, :mod:`~.store` (the sample files),
:mod:`~.report` (text, CSV, JSON, box plots), :mod:`~.run`.
"""

from .executors import check_scheduler
from .run import CampaignResult, run_campaign
from .sampling import Choice, Fixed, Normal, Uniform, distribution, percent
from .spec import Campaign, Sample
from .worker import RECORD_FORMAT, run_sample

__all__ = [
    "Fixed", "Uniform", "Normal", "Choice", "percent", "distribution",
    "Sample", "Campaign", "CampaignResult", "run_campaign", "run_sample",
    "RECORD_FORMAT", "check_scheduler",
]
