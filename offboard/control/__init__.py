"""Controller library: EHGO-RLS-DI and baselines behind one Controller protocol."""

from offboard.control.base import Controller
from offboard.control.factory import CONTROLLERS, build_controller
from offboard.control.gains import Gains, load_gains

__all__ = ["CONTROLLERS", "Controller", "Gains", "build_controller", "load_gains"]
