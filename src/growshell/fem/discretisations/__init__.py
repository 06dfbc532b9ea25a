"""What a model is discretised on, and the kind of case as one axis of the pipeline: the
parameter box of a formula case (:mod:`.box`), the prisms of a mesh case (:mod:`.prisms`), their
regions (:mod:`.regions`) and the shells that say what differs between the kinds (:mod:`.shells`)."""
