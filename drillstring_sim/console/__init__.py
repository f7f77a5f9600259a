"""The driller's console: a live web page of the rig (``drillstring-console``).

:mod:`~drillstring_sim.console.core` holds the logic (history, severity index, command
checks; no transport, no network), :mod:`~drillstring_sim.console.server` the web server,
``static/`` the page and its vendored plotting library (uPlot, MIT licence beside it).
"""
