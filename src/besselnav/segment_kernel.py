"""Moved: the batch kernel is :mod:`besselnav.engines.batch`, the status numbers are in
:mod:`besselnav.engines.rules`.  Kept only so that ``sweep_plots`` (being reworked on another
branch) imports unchanged; remove it once nothing imports it."""

from .engines.rules import REJECTED as REJECTED
