"""The files of a simulation: a formula case's (:mod:`.formula`) and a mesh case's (:mod:`.mesh`)."""
