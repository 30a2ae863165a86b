"""Acquisition: how good each query is.  The information-gain kernels (Eq. 9), expected
volume removal (DemPref's objective), random scores, and the interface an agent uses."""

from inquire_opt.acquisition.base import (
    ACQUISITIONS,
    Acquisition,
    InformationGain,
    RandomAcquisition,
    VolumeRemoval,
    get_acquisition,
    register_acquisition,
)
from inquire_opt.acquisition.information_gain import GainWorkspace, gains

__all__ = [
    "Acquisition",
    "ACQUISITIONS",
    "InformationGain",
    "VolumeRemoval",
    "RandomAcquisition",
    "get_acquisition",
    "register_acquisition",
    "GainWorkspace",
    "gains",
]
