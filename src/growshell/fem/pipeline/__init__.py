"""One pipeline for every case: the plan (:mod:`.plan`, no NGSolve), the shared run state
(:mod:`.run`), one unit per phase (:mod:`.phases`, :mod:`.designed_path`) and the entry points
(:mod:`.simulate`: simulate_growth, resolve_on_mesh)."""
