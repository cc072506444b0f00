"""Figures and tables from sweep stores: the code behind ``netswarm figures`` and the scripts in
``analysis/`` (statistics in :mod:`~netswarm.analysis.stats`, drawing in :mod:`~netswarm.analysis.plotting`,
the paper's figures in :mod:`~netswarm.analysis.paper_figures`, the message-loss figures and the command in
:mod:`~netswarm.analysis.figures`, Fig. 12's recorded run in :mod:`~netswarm.analysis.failure`, the
robustness tables in :mod:`~netswarm.analysis.robustness`, a page's tables against the same tables printed
again in :mod:`~netswarm.analysis.compare`)."""
