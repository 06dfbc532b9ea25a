"""Growth design under loads: the fit of the correction (:mod:`.fit`) and the route that runs
the simulation, fits and re-measures (:mod:`.compensate`)."""
