"""The figures of the commands, composed from the primitives of :mod:`ntrailer.viz.plot`.

One module per family of figures, each returning ``matplotlib.figure.Figure`` objects
that the caller saves (:func:`ntrailer.viz.plot.save_figure`):

:mod:`ntrailer.viz.figures.paper`
    The paper's Figs 3-10, as ``ntrailer reproduce`` draws them.
:mod:`ntrailer.viz.figures.roa`
    The region of attraction of ``ntrailer sweep``.

They read results and tables only: they never simulate, and never import the
commands (``reproduce``, ``sweep``) that call them.
"""
