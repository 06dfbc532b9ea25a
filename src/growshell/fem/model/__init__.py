"""The finite element model of a growing shell: the energy over a region (:mod:`.shell_model`), the
neo-Hookean law, the growth field and its coefficient functions, the exact reference map, the
thickened path shell, and what holds and loads the shell (:mod:`.boundary`)."""
