"""The application layer: what each command does, as typed requests and outcomes a library user,
the CLI and a service call alike. One module per job:

- :mod:`~lcpersona.app.classify` interpret a command, a batch or a passenger's turn;
- :mod:`~lcpersona.app.drive` a command in, a closed-loop drive out (``DriveRequest`` -> ``DriveReport``);
- :mod:`~lcpersona.app.presets` the style tables, the intensity curve, one open-loop plan, the demo;
- :mod:`~lcpersona.app.sweep` the personalised dataset (sweep, sensitivity);
- :mod:`~lcpersona.app.evaluate` complete SUMO drives (the paper's KPI table) and the stress test;
- :mod:`~lcpersona.app.accuracy` the interpreter's accuracy on the evaluation sets;
- :mod:`~lcpersona.app.interop` Apollo files, the RAG dataset, generated commands, profiles.
- :mod:`~lcpersona.app.service` all of it over HTTP (``lcpersona serve``; FastAPI, docs/service.md).

Every call returns an :class:`~lcpersona.app.outcome.Outcome` (its JSON object, its text, warnings
and exit code) and never prints; bad input raises :class:`~lcpersona.errors.LcPersonaError`.
Heavy imports happen inside the calls, so importing this package is cheap."""

from lcpersona.app.outcome import Interrupted, Outcome

__all__ = ["Interrupted", "Outcome"]
