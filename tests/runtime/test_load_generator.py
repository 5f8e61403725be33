from textop.generator.stream import GESTURE_TEMPERATURE, ONSET_BOOST
from textop.runtime.app import RunOptions, load_generator


def test_run_options_carry_the_guidance_onset_to_the_stream():
    """`textop run --onset-boost` / `textop serve generator --onset-boost` reach the stream; unset, its default."""
    assert load_generator(RunOptions(backend="torch")).onset_boost == ONSET_BOOST
    assert load_generator(RunOptions(backend="torch", onset_boost=1.0)).onset_boost == 1.0


def test_run_options_carry_the_gesture_temperature_to_the_stream():
    """`textop run --gesture-temperature` / `textop serve generator --gesture-temperature` reach the stream."""
    assert load_generator(RunOptions(backend="torch")).gesture_temperature == GESTURE_TEMPERATURE
    assert load_generator(RunOptions(backend="torch", gesture_temperature=1.0)).gesture_temperature == 1.0
