"""Occupied-area survey: what has become occupied since the base map was made, in square metres.

Stages, one module each: ``reference`` (what the base map explains), ``evidence`` (the change
grid, with its numba kernel in ``_kernels``), ``cleanup`` (radius outlier removal and Euclidean
clustering, PCL semantics), ``measure`` with ``fitting`` (area estimators: the thesis's weighted
cells, and shapes fitted to the raw end points), ``tracking`` (stable ids, end times, history);
``pipeline`` (the ``Survey`` that runs them), ``poses`` (where poses come from), ``report`` (totals
and zones) and ``evaluate`` (comparison with ground truth). Settings live in ``config``.
"""
