"""Exceptions raised by uvms_pin.

Every error names the problem and, where there is one, the fix. All derive from
:class:`UvmsError`; the value-type errors also derive from :class:`ValueError`
so that generic ``except ValueError`` handlers keep working.
"""

from __future__ import annotations


def caused_by_interrupt(exc: BaseException | None) -> bool:
    """True if ``exc`` is a KeyboardInterrupt or was raised because of one.

    Ctrl-C that lands while compiled (numba) code runs surfaces as another
    error (a SystemError) whose cause or context chain holds the
    KeyboardInterrupt; callers treat those as interruptions, never as failures.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


class UvmsError(Exception):
    """Base class of every error uvms_pin raises on purpose."""


class ModelError(UvmsError, ValueError):
    """The robot description cannot be used (malformed URDF, unsupported joint, bad inertia)."""


class ModelFileNotFoundError(ModelError, FileNotFoundError):
    """The URDF file given does not exist."""


class GeometryError(ModelError):
    """A link lacks the cylinder geometry that the hydrodynamic model needs."""


class ParameterError(UvmsError, ValueError):
    """A physical parameter or gain is out of its valid range (negative mass, gamma_2 >= 1, ...)."""


class StepSizeError(ParameterError):
    """The integration time step is non-positive, non-finite, or too large for the dynamics."""


class StateError(UvmsError, ValueError):
    """A state or input vector has the wrong shape or non-finite entries."""


class SimulationDiverged(UvmsError, RuntimeError):
    """A run left the valid state region. ``.results`` holds everything computed up to then.

    Attributes
    ----------
    time : float
        Simulation time (s) of the last valid sample.
    quantity : str
        The quantity that failed (``"q"``, ``"v"``, ``"I"`` or ``"u"``).
    results : uvms_pin.sim.results.Results or None
        The run truncated at the last valid sample.
    """

    def __init__(self, message: str, *, time: float = float("nan"), quantity: str = "", results=None):
        super().__init__(message)
        self.time = time
        self.quantity = quantity
        self.results = results


class SimulationInterrupted(UvmsError, KeyboardInterrupt):
    """A run was interrupted (Ctrl-C). ``.results`` holds everything computed up to then."""

    def __init__(self, message: str, *, time: float = float("nan"), results=None):
        super().__init__(message)
        self.time = time
        self.results = results


class OptionalDependencyError(UvmsError, ImportError):
    """An optional extra (meshcat, distributed, ...) is needed and not installed."""


class ScenarioError(ParameterError):
    """A scenario (file, dict or ``--set`` override) is invalid: unknown key, wrong type, value out of
    range, or a file it names does not exist. The message starts with the dotted key at fault
    (``controllers.NN-NFTSM.gamma2``) and says what would be valid.

    Attributes
    ----------
    key : str
        Dotted path of the offending entry (``""`` for the scenario as a whole).
    """

    def __init__(self, message: str, *, key: str = ""):
        super().__init__(message)
        self.key = key


class CampaignInterrupted(UvmsError, KeyboardInterrupt):
    """A campaign was interrupted (Ctrl-C). The samples finished so far are kept.

    Attributes
    ----------
    result : uvms_pin.campaign.CampaignResult or None
        The report of the finished samples (their files stay in the output folder,
        so that ``resume`` completes the rest).
    """

    def __init__(self, message: str, *, result=None):
        super().__init__(message)
        self.result = result


class ResultsFileError(StateError):
    """A saved file cannot be read: a results ``.npz`` or a run folder's ``run.json`` that is truncated,
    corrupt or not one of uvms_pin's. The message names the file and what to do.

    Attributes
    ----------
    path : str
        The file at fault.
    """

    def __init__(self, message: str, *, path=""):
        super().__init__(message)
        self.path = str(path)


class OutputFolderError(ParameterError):
    """An output folder cannot be written: it exists and is not empty (and overwriting was not asked
    for), another run is writing into it, or it lies below a file. The message names the folder and the fix.

    Attributes
    ----------
    path : str
        The folder at fault.
    """

    def __init__(self, message: str, *, path=""):
        super().__init__(message)
        self.path = str(path)


class InsufficientMemoryError(ParameterError, MemoryError):
    """A run's arrays would not fit in the memory available; refused before it starts.

    Attributes
    ----------
    needed, available : int
        Bytes the run's arrays need, and bytes the machine has available.
    """

    def __init__(self, message: str, *, needed: int = 0, available: int = 0):
        super().__init__(message)
        self.needed = int(needed)
        self.available = int(available)


class CampaignError(ParameterError):
    """A campaign cannot run as asked: a damaged or incomplete sample file in its output folder, samples
    of another campaign there, or a malformed scheduler address. The message names the file (and line)
    or the field at fault, and the fix."""
