"""The package's own controllers, run by the loop (:mod:`besselnav.loop`): Bessel's controller
composed of its avoidance parts.

* :mod:`.reflex`: the reflex at a contact (the contact rule and eq. 6 under a boundary rule);
* :mod:`.fitted`: the controller on the start fit's segment (the paper's robot).
"""
