"""``linkage view``: an interactive viser viewer to drag pivots and watch the curves.

:mod:`.state` is the pure editing model (the bike at the shown stroke:
:mod:`.pose`; Save, Save as and Reload: :mod:`.saving`), :mod:`.scene` pushes a solved state
to viser scene handles, :mod:`.app` wires the GUI: its panels are built by
:mod:`.panels` (what they show: :mod:`.readout`), photo tracing is
:mod:`.tracing`.  viser is imported only by :mod:`.scene` and :mod:`.app`.
"""

from .app import run as _run
from .pose import Pose
from .state import EditorState

__all__ = ["EditorState", "Pose", "run"]


def run(bike, *, host: str = "127.0.0.1", port: int = 8080, block: bool = True, **options):
    """Serve the viewer for ``bike``; see :func:`linkage.viewer.app.run` (``read_only``, ``save_dir``, ``steps``)."""
    return _run(bike, host=host, port=port, block=block, **options)
