"""The parts of Bessel's avoidance that the controllers compose (``docs/avoidance.md``).

* :mod:`.contact`: when a sampled robot's distance reading is a contact (:class:`ContactRule`);
* :mod:`.boundary`: what happens at a boundary, the paper's switching law with the engines'
  guards (:class:`BoundaryRule`, and :class:`Rule`, the interface of every such rule);
* :mod:`.guarded`: the guarded rule, eq. (6) with the speed after a switch capped and cascades
  broken (:class:`GuardedRule`);
* :mod:`.sensed_map`: a map built from distance readings and odometry (:class:`SensedMap`).
"""
