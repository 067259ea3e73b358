"""The operator console: a person answers the ego's visual questions in a browser, with the latency
injected and the response measured (``python -m lavqa_sumo.console``; :mod:`.app` the server and its
CLI, :mod:`.runner` the trials in real time, :mod:`.study` the study's settings, order and tables; the
page is ``static/index.html``)."""
