"""Interpretation of a passenger's words: the style, level and stated speeds of a command, or why it is
not answered. The rooms (docs/interpretation.md, Rooms), each importing only the ones before it:
:mod:`~lcpersona.cache`, :mod:`~lcpersona.interpret.rules`,
:mod:`~lcpersona.interpret.retrieval`, :mod:`~lcpersona.interpret.model`, then
:mod:`~lcpersona.interpret.llm`, :mod:`~lcpersona.interpret.feedback` and
:mod:`~lcpersona.interpret.accuracy`. Their cache folder is :mod:`lcpersona.cache`, shared with the
passenger profiles."""
