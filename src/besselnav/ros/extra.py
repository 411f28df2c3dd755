"""The optional libraries of :mod:`besselnav.ros`, imported when asked for, refused in one line
naming the extra that installs them."""

from __future__ import annotations

from typing import Any

from .._validation import ParameterError

#: How the ``ros`` extra is installed, from an index and from a checkout.
ROS_EXTRA = "pip install 'besselnav[ros]' (from a checkout: pip install '.[ros]')"


def typestore(option: str = "--record") -> Any:
    """The ROS 2 Humble message types of ``rosbags`` (a ``Typestore``).

    Raises
    ------
    ParameterError
        Naming ``option`` (what asked for a bag) when ``rosbags`` is not installed.
    """
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ParameterError(option, f"ROS 2 bags need the rosbags library: {ROS_EXTRA}") from None
    return get_typestore(Stores.ROS2_HUMBLE)


__all__ = ["ROS_EXTRA", "typestore"]
