"""The reference MvCHM baseline: cardboard human modelling + pillar aggregation.

Modules, in pipeline order: ``boxes`` (2D box sources), ``standing`` (standing points),
``cardboard`` (boxes -> coloured world points), ``pillars`` (points -> pillar features),
``model`` (PointNet + BEV network), ``targets`` (Gaussian targets, focal loss), ``decode``
(heatmap -> detections in metres), ``train`` / ``predict`` (the two commands' API).

``cardboard``, ``boxes`` and ``decode`` need numpy only; torch is imported by the modules that
use it (``pillars``, ``model``, ``targets``, ``standing``'s learned regressor, ``train``,
``predict``), never by ``import mvbench``.
"""
