import pytest

from textop.runtime.commands import MAX_TEXT_CHARS, CommandBoard, CommandError, validate_text


@pytest.mark.parametrize(
    "bad,message",
    [("", "empty command"), ("   \n", "empty command"), ("x" * (MAX_TEXT_CHARS + 1), "too long"),
     ("walk\x00forward", "control characters"), (None, "must be a string"), (42, "must be a string")],
)  # fmt: skip
def test_bad_commands_are_refused_with_a_reason(bad, message):
    with pytest.raises(CommandError, match=message):
        validate_text(bad)


def test_text_is_normalised():
    assert validate_text("  wave   left\thand ") == "wave left hand"
    assert validate_text("ｗａｌｋ") == "walk"  # full-width forms fold to ASCII


def test_board_keeps_previous_text_on_error():
    board = CommandBoard()
    assert board.current().text == "stand"
    board.submit("walk forward")
    with pytest.raises(CommandError):
        board.submit("")
    assert board.current().text == "walk forward" and board.seq == 1
    assert [c.text for c in board.history] == ["stand", "walk forward"]
