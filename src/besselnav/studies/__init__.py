"""What the package computes with the engines: the paper's example (:mod:`.paper`), the three
controllers compared (:mod:`besselnav.studies.comparison`), the sample-rate study
(:mod:`.rate_study`) and sweeps over start poses by the batch engine
(:mod:`besselnav.studies.sweep`).  No figures: those are in :mod:`besselnav.plots`."""
