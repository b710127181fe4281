"""Every figure flexarm draws, in one package: the paper's figures of a run
(:mod:`.runs`: Figs. 7–9, 14, 15, and :func:`~.runs.save_figures`), Table III
(:mod:`.table3`), a study's figures (:mod:`.studies`) and a comparison's (:mod:`.compare`).

Figures are :class:`matplotlib.figure.Figure` objects made without pyplot (no global state,
no display needed); :func:`flexarm.figures.runs.save_figures` writes them whole or not at all.
The modules that read results back — a saved run or a study directory for ``flexarm plot``
(:mod:`flexarm.saved_figures`), a study's report — draw nothing themselves: they ask these.
"""
