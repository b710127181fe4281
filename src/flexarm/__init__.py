"""flexarm — simulation and control of single-link flexible manipulators touching their
environment.

The public API is what the README uses (imported on first use, so ``import flexarm`` and
the command line stay light)::

    from flexarm import plant_preset, APIDSMC, SimSettings, simulate
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

try:
    __version__ = _version("flexarm")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

#: public name → the module that defines it
_PUBLIC = {
    "APIDSMC": "flexarm.control.apidsmc",
    "CompiledController": "flexarm.control.base",
    "Internal": "flexarm.control.base",
    "HoldVoltage": "flexarm.control.pd",
    "PDController": "flexarm.control.pd",
    "controller_class": "flexarm.control.registry",
    "ParameterError": "flexarm.errors",
    "SimulationError": "flexarm.errors",
    "load_scenario": "flexarm.io.scenario",
    "EnvironmentParams": "flexarm.params",
    "FrictionParams": "flexarm.params",
    "InitialState": "flexarm.params",
    "LinkParams": "flexarm.params",
    "MotorParams": "flexarm.params",
    "PlantParams": "flexarm.params",
    "SensorParams": "flexarm.params",
    "SimSettings": "flexarm.params",
    "plant_preset": "flexarm.params",
    "simulate_batch": "flexarm.sim.batch",
    "simulate": "flexarm.sim.engine",
    "SimulationResult": "flexarm.sim.result",
    "run": "flexarm.jobs",
    "sweep": "flexarm.jobs",
    "monte_carlo": "flexarm.jobs",
    "study": "flexarm.jobs",
    "compare": "flexarm.jobs",
    "stability": "flexarm.jobs",
    "tune": "flexarm.jobs",
    "identify": "flexarm.identification.fit",
    "excite": "flexarm.identification.excite",
    "read_log": "flexarm.identification.log",
    "Tuning": "flexarm.jobs",
    "Status": "flexarm.sim.status",
}

__all__ = ["__version__", *sorted(_PUBLIC)]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flexarm' has no attribute {name!r}")


def __dir__():
    return __all__
