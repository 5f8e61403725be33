import socket

import numpy as np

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
