"""What a finished run measures: the sampling of a solved model (:mod:`.sampling`), the shape
error (:mod:`.shape_error`) and the report (:mod:`.report`: warnings, simulation.json)."""
