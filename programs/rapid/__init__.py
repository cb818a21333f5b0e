"""Import of ABB RAPID weld modules (``*.mod``) as weld programs: ``convert MODULE.mod``.

:mod:`lexer` (RAPID's lexical rules) -> :mod:`parser` (a small model of the module)
-> :mod:`interpret` (the module run as RAPID runs it: data, procedures, loops, Offs and
RelTool evaluated into moves and events in the work object's frame) -> :mod:`emit` (the
weld language) ; :mod:`importer` ties them together with the bounds and the pre-check.
"""
