"""rotor_twin.faults: malfunction forces with analytic Jacobians.

One numba kernel per kind (``kernels``), used by the Newmark loop one instant
at a time and by harmonic balance on whole periods via ``Fault.evaluate``.
"""

from rotor_twin.faults.base import Fault
from rotor_twin.faults.crack import Crack
from rotor_twin.faults.kernels import fault_eval, fault_eval_many
from rotor_twin.faults.oil_film import OilFilm
from rotor_twin.faults.registry import FAULT_KINDS, build_faults, make_fault
from rotor_twin.faults.rub import PartialRub, Rub

__all__ = [
    "FAULT_KINDS",
    "Crack",
    "Fault",
    "OilFilm",
    "PartialRub",
    "Rub",
    "build_faults",
    "fault_eval",
    "fault_eval_many",
    "make_fault",
]
