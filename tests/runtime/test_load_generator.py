from textop.generator.stream import ONSET_BOOST
from textop.runtime.app import RunOptions, load_generator


def test_run_options_carry_the_guidance_onset_to_the_stream():
    """`textop run --onset-boost` / `textop serve generator --onset-boost` reach the stream; unset, its default."""
    assert load_generator(RunOptions(backend="torch")).onset_boost == ONSET_BOOST
    assert load_generator(RunOptions(backend="torch", onset_boost=1.0)).onset_boost == 1.0
