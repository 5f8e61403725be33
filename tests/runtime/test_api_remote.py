import json
import socket
import threading
import urllib.error
import urllib.request
from types import SimpleNamespace

import pytest
from helpers import synthetic_motion

from textop.runtime.api import ApiServer, check_token_policy
from textop.runtime.commands import CommandBoard
from textop.runtime.remote import GeneratorServer, RemoteGenerator


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _post(url, body, token=None):
    req = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST")
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_http_api_commands_tokens_and_errors():
    board = CommandBoard()
    stops = []
    api = ApiServer(board, port=_free_port(), token="s3cret", status=lambda: {"ticks": 7}, estop=stops.append).start()
    base = f"http://127.0.0.1:{api.address[1]}"
    try:
        assert _post(base + "/command", {"text": "walk forward"}, "s3cret") == (
            200, {"ok": True, "seq": 1, "text": "walk forward", "understood_as": None, "similarity": None})  # fmt: skip
        assert _post(base + "/command", {"text": "jump"}, "wrong")[0] == 401
        assert _post(base + "/command", {"text": "jump"})[0] == 401
        code, body = _post(base + "/command", {"text": "  "}, "s3cret")
        assert code == 400 and "empty command" in body["error"]
        code, body = _post(base + "/command", {"text": "x" * 500}, "s3cret")
        assert code == 400 and "too long" in body["error"]
        code, body = _post(base + "/command", {"txt": "walk"}, "s3cret")
        assert code == 400 and 'missing field "text"' in body["error"] and "'txt'" in body["error"]
        assert _post(base + "/estop", {}, "s3cret")[0] == 200 and stops == ["api"]
        assert board.current().text == "walk forward"
        req = urllib.request.Request(base + "/status", headers={"Authorization": "Bearer s3cret"})
        with urllib.request.urlopen(req, timeout=5) as r:
            assert json.loads(r.read()) == {"ticks": 7}
    finally:
        api.close()


def test_the_api_says_what_a_command_was_understood_as_and_refuses_what_it_did_not_understand():
    """Real MiniLM embeddings against a small known vocabulary: a close phrasing is mapped and answered with the
    text it maps to; a far one is refused with the closest known text, and nothing changes."""
    from textop.text import get_encoder
    from textop.text.understand import Vocabulary

    board = CommandBoard()
    vocab = Vocabulary(get_encoder("minilm"), ["stand", "walk", "raise up left hand"], 0.6, unsupported=["sit down"])
    board.interpreter = vocab.understand
    api = ApiServer(board, port=_free_port()).start()
    base = f"http://127.0.0.1:{api.address[1]}"
    try:
        code, body = _post(base + "/command", {"text": "raise the left hand"})
        assert code == 200 and body["understood_as"] == "raise up left hand" and body["similarity"] > 0.8
        before = board.current()
        code, body = _post(base + "/command", {"text": "recite a poem about the sea"})
        assert code == 400 and "not understood" in body["error"] and "closest known" in body["error"]
        assert board.current() is before and board.seq == 1  # the robot keeps doing what it did
        code, body = _post(base + "/command", {"text": "sit down please"})
        assert code == 400 and "'sit down', which the model has no data for" in body["error"] and board.seq == 1
        code, body = _post(base + "/command", {"text": "walk"})
        assert body["understood_as"] == "walk" and body["similarity"] == 1.0
    finally:
        api.close()


def test_binding_beyond_loopback_needs_a_token():
    with pytest.raises(ValueError, match="needs a token"):
        check_token_policy("0.0.0.0", None)
    check_token_policy("0.0.0.0", "t")
    check_token_policy("127.0.0.1", None)


class ClipGenerator:
    def __init__(self):
        self.motion, self.i, self.seeds = synthetic_motion(200), 0, []

    def reset(self, initial=None, seed=None):
        self.seeds.append(seed)
        self.i = 0

    def step(self, text):
        self.i += 8
        return SimpleNamespace(motion=self.motion.slice(self.i - 8, self.i))


def _serve(gen, port, token):
    server = GeneratorServer(gen, f"127.0.0.1:{port}", token=token)
    t = threading.Thread(target=server.serve_forever, daemon=True)
    t.start()
    return server, t


def test_remote_generator_round_trip_token_and_reconnect():
    port = _free_port()
    gen = ClipGenerator()
    server, thread = _serve(gen, port, "tok")
    client = RemoteGenerator(f"tcp://127.0.0.1:{port}", token="tok", timeout_s=0.5)
    client.reset(synthetic_motion(3), seed=4)
    prim = client.step("walk")
    assert prim.motion.num_frames == 8 and gen.seeds == [4]
    with pytest.raises(RuntimeError, match="empty command"):
        client.step("")
    bad = RemoteGenerator(f"127.0.0.1:{port}", token="nope", timeout_s=0.5)
    with pytest.raises(PermissionError, match="refused the token"):
        bad.step("walk")
    # link loss: the server goes away, calls time out cleanly...
    server.stop()
    thread.join(2)
    server.close()
    with pytest.raises(ConnectionError, match="did not answer"):
        client.step("walk")
    # ...and the same client works again once the server is back
    server2, _ = _serve(ClipGenerator(), port, "tok")
    try:
        client.reset(None)
        assert client.step("walk").motion.num_frames == 8
    finally:
        server2.stop()
        client.close()
        bad.close()


def test_a_taken_port_is_a_one_line_error_and_zero_means_any_free_port():
    from textop.runtime.app import PortError, claim_port

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        taken = s.getsockname()[1]
        with pytest.raises(PortError, match=rf"--api-port {taken}: cannot listen.*--api-port 0"):
            claim_port("127.0.0.1", taken, "--api-port")
    free = claim_port("127.0.0.1", 0, "--port")
    assert free > 0 and claim_port("127.0.0.1", free, "--port") == free
