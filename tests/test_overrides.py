import pytest

from textop.overrides import apply_overrides
from textop.tracker.config import preset


def test_nested_fields_are_set_with_python_literals():
    cfg = apply_overrides(preset("cpu"), ["env.assist.decay_iterations=300", "env.dr.push_interval_s=[2, 4]",
                                          "ppo.schedule=adaptive"])  # fmt: skip
    assert cfg.env.assist.decay_iterations == 300
    assert cfg.env.dr.push_interval_s == (2, 4)  # tuple fields stay tuples
    assert cfg.ppo.schedule == "adaptive"


@pytest.mark.parametrize("item", ["env.assist.nope=1", "env.nope.x=1", "no_equals_sign"])
def test_bad_items_name_the_problem(item):
    with pytest.raises(ValueError, match="unknown config key|expected KEY=VALUE"):
        apply_overrides(preset("cpu"), [item])


@pytest.mark.parametrize(("value", "expected"), [("true", True), ("False", False), ("0", False), ("yes", True)])
def test_bool_fields_read_words(value, expected):
    """'false' must not become the (truthy) string 'false'."""
    cfg = apply_overrides(preset("cpu"), [f"env.assist.enabled={value}"])
    assert cfg.env.assist.enabled is expected


@pytest.mark.parametrize("item", ["env.assist.enabled=maybe", "env.assist.decay_iterations=many"])
def test_wrongly_typed_values_name_the_key(item):
    with pytest.raises(ValueError, match=item.split("=")[0]):
        apply_overrides(preset("cpu"), [item])
