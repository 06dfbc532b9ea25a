"""From a growth design to a layered program a material can make, and its verification.

The paper's growth ``G(theta, Z)`` varies continuously through the thickness and has no
bounds; a fabricated shell has a few layers, each with an in-plane growth within a
material's limits (``[fabrication]``, :mod:`growshell.fabrication.settings`).  Modules:

- :mod:`~growshell.fabrication.settings`: the ``[fabrication]`` table (no NumPy work);
- :mod:`~growshell.fabrication.program`: :class:`LayerProgram`, the projection of a design;
- :mod:`~growshell.fabrication.paths`: print paths along each layer's direction field;
- :mod:`~growshell.fabrication.verify`: the FE simulation of a program (NGSolve, lazily);
- :mod:`~growshell.fabrication.optimise`: the program improved within its bounds by the FE
  equilibrium of the layered shell (the Levenberg-Marquardt loop of ``compensate``);
- :mod:`~growshell.fabrication.files`: ``layers.csv``, ``fabrication.json``, the figure;
- :mod:`~growshell.fabrication.fabricate`: :func:`fabricate_design`, :class:`Fabrication`.
"""
