import socket

import numpy as np
import pytest

from textop.runtime.commands import CommandBoard


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_web_ui_submits_commands_and_shows_them():
    from textop.runtime.web import WebUI

    board, estops = CommandBoard(), []
    ui = WebUI(board, port=_free_port(), on_estop=estops.append)
    try:
        ui.submit("wave left hand", "web")
        assert board.current().text == "wave left hand" and "wave left hand" in ui.message.content
        ui.submit("   ", "web")
        assert board.current().text == "wave left hand" and "Refused" in ui.message.content
        ui.on_estop("web e-stop")
        assert estops == ["web e-stop"]
        from textop.runtime.web import _timeline_markdown

        assert "**wave left hand** (web)" in _timeline_markdown(board)
        from types import SimpleNamespace

        state = SimpleNamespace(root_pos=np.array([0, 0, 0.76]), base_quat=np.array([1.0, 0, 0, 0]),
                                dof_pos=np.zeros(29))  # fmt: skip
        ref = SimpleNamespace(root_pos=np.zeros((5, 3)), root_quat=np.tile([1.0, 0, 0, 0], (5, 1)),
                              dof_pos=np.zeros((5, 29)))  # fmt: skip
        ui.hook({"state": state, "ref": ref})
        assert ui._latest[0].shape == (36,)
    finally:
        ui.close()


def test_the_ghost_is_blue_in_every_viewer_and_the_page_says_so():
    """mjviser colours a geom by its material before its rgba: the ghost's geoms carry no material."""
    from textop.motion.render import GHOST_RGBA, scene_spec

    m = scene_spec(ghost=True).compile()
    ghost = [i for i in range(m.ngeom) if m.body(m.geom_bodyid[i]).name.startswith("ghost_")]
    assert ghost and all(m.geom_matid[i] == -1 for i in ghost)
    assert all(list(m.geom_rgba[i]) == pytest.approx(GHOST_RGBA) for i in ghost)
    from textop.runtime import web

    assert "dance" not in web.QUICK_COMMANDS and "walk forward" in web.QUICK_COMMANDS
