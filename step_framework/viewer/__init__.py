"""``step-view``: one static HTML page over a run folder, to read episodes decision by decision.

:mod:`.load` reads the run folder into plain data, :mod:`.site` writes ``index.html`` with that
data, its script and its style inlined (no server, no network: it opens from disk), and
:mod:`.cli` is the command. Images stay where the recorder wrote them and are linked by
relative paths.
"""
