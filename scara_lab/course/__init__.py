"""The course on top of the pipeline: derivations, the apps' models, plots and widgets.

:mod:`.plots` and :mod:`.widgets` are the only modules of the package that
import matplotlib and ipywidgets.
"""
