"""What a typed command is understood as: side words respected, known phrasings used, typos read, the generator acts
on it."""

from __future__ import annotations

import pytest

from textop.text.understand import Vocabulary, edit_distance, side_of


@pytest.fixture(scope="module")
def encoder():
    from textop.text import get_encoder

    return get_encoder("minilm")


def test_side_of():
    assert side_of("wave your Left hand") == "left" and side_of("turn right") == "right"
    assert side_of("stand") is None and side_of("left and right") is None and side_of("upright") is None


def test_a_command_naming_one_side_never_means_the_other(encoder):
    vocab = Vocabulary(encoder, ["raise up left hand", "raise up right hand", "stand"], 0.5)
    for typed, side in (("lift your left hand", "left"), ("hold your right hand up high", "right"),
                        ("left arm up", "left"), ("put the right arm up", "right")):  # fmt: skip
        assert side_of(vocab.understand(typed).known) == side, typed
    # Without the rule MiniLM puts some of these on the wrong side: the rule is what makes them right.
    sims = vocab._emb @ vocab._unit(encoder.encode(["lift your left hand"]))[0]
    assert abs(sims[0] - sims[1]) < 0.05  # wording alone barely separates the sides


def test_a_command_naming_both_hands_never_means_one(encoder):
    vocab = Vocabulary(encoder, ["raise up left hand", "raise up right hand", "raise up both hands", "stand"], 0.5)
    for typed in ("lift your hands up high", "hands up", "put both arms up", "raise your arms"):
        assert vocab.understand(typed).known == "raise up both hands", typed
    one_sided = Vocabulary(encoder, ["raise up right hand", "stand"], 0.5)  # no two-handed text known: no rule
    assert one_sided.understand("hands up").known == "raise up right hand"


def test_known_phrasings_carry_their_label(encoder):
    vocab = Vocabulary(encoder, ["walk", "stand"], 0.6, aliases={"take a few steps forward": "walk", "x": "nope"})
    u = vocab.understand("take a few steps forward")
    assert (u.known, u.similarity, u.understood, u.via) == ("walk", 1.0, True, "take a few steps forward")
    assert "nope" not in vocab.target.values()  # an alias of a text the model does not know is dropped
    u = vocab.understand("please take some steps forward")
    assert u.known == "walk" and u.via == "take a few steps forward" and "via" in u.describe()
    assert not vocab.understand("recite a poem").understood


def test_edit_distance_counts_swaps_as_one_edit():
    assert edit_distance("rnu", "run") == 1 and edit_distance("bakwards", "backwards") == 1
    assert edit_distance("walk", "walk") == 0 and edit_distance("walk", "talks") == 2 and edit_distance("", "ab") == 2


def test_typos_are_read_as_the_known_words_they_miss(encoder):
    vocab = Vocabulary(encoder, ["run", "bow", "walk backwards", "stand still", "jump forward"], 0.6)
    for typed, known in (("rnu", "run"), ("bwo", "bow"), ("walk bakwards", "walk backwards"),
                         ("standstill", "stand still"), ("Walk Bakwards", "walk backwards")):  # fmt: skip
        u = vocab.understand(typed)
        assert (u.known, u.similarity, u.understood) == (known, 1.0, True), typed
    # English words are left alone even one letter from a known word, and an unknown word with no near one stays
    assert vocab.corrected("hop and bot") == "hop and bot" and vocab.corrected("zzqxv run") == "zzqxv run"
    # Without the fix the typos are far from what they mean
    assert vocab._match("rnu")[0] != "run" or vocab._match("rnu")[1] < 0.9


def test_the_generator_acts_on_what_it_understood():
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.stream import StreamingGenerator

    model = MotionGenerator.load(bundled_model_path())
    gen = StreamingGenerator(model)
    assert gen.acted_text("lift your left hand") == "raise up left hand"
    assert gen.acted_text("walk") == "walk" and gen.acted_text("") == ""
    assert gen.acted_text("recite a poem") == "recite a poem"  # not understood: as typed (the runtime refuses it)
    assert StreamingGenerator(model, understand=False).acted_text("lift your left hand") == "lift your left hand"


def test_a_motion_without_data_is_refused_though_a_known_text_is_near(encoder):
    """By wording, 'please sit down' is above the threshold from a squat; nearer still to the unsupported 'sit down',
    it is refused, saying what it was like and the closest known text. A model that knows the text drops it from
    the list."""
    from textop.text.paraphrase import UNSUPPORTED

    aliases = {"squat down": "hold a horse stance", "stand still": "stand"}
    plain = Vocabulary(encoder, ["hold a horse stance", "stand"], 0.45, aliases)
    assert plain.understand("please sit down").understood  # without the list: acted on as a squat
    vocab = Vocabulary(encoder, ["hold a horse stance", "stand"], 0.45, aliases, UNSUPPORTED)
    u = vocab.understand("please sit down")
    assert not u.understood and u.unsupported == "sit down" and u.known == "hold a horse stance"
    assert "no data" in u.describe() and vocab.understand("sti down").unsupported == "sit down"  # a typo too
    assert vocab.understand("squat down").understood and vocab.understand("stand still").understood
    knows = Vocabulary(encoder, ["sit down", "stand"], 0.5, unsupported=UNSUPPORTED)
    assert knows.understand("sit down").understood and "sit down" not in knows.unsupported


def test_telling_it_to_stop_an_action_means_stand_not_that_action(encoder):
    """By wording "stop walking" is nearest `walk`; the grammar's stop phrasings make it, and its kind, a stand."""
    from textop.text.paraphrase import paraphrases

    texts = ["walk", "run", "stand", "turn left"]
    vocab = Vocabulary(encoder, texts, 0.6, {p: t for t in texts for p in paraphrases(t)})
    bare = Vocabulary(encoder, texts, 0.6)
    assert bare.understand("stop walking").known == "walk"  # what MiniLM alone makes of it
    for typed in ("stop walking", "please stop running", "quit moving around", "stop turning"):
        assert vocab.understand(typed).known == "stand", typed
    assert vocab.understand("come closer please").known == "walk"


def test_a_pace_never_outweighs_the_direction(encoder):
    """By wording "walk back slowly" is nearest `walk slowly`, forward; with the grammar's paces the direction holds."""
    from textop.text.paraphrase import paraphrases

    texts = ["walk", "walk slowly", "walk backwards", "walk sideways to the left", "turn left", "stand"]
    vocab = Vocabulary(encoder, texts, 0.6, {p: t for t in texts for p in paraphrases(t)})
    assert Vocabulary(encoder, texts, 0.6).understand("walk back slowly").known == "walk slowly"
    for typed, known in (("walk back slowly", "walk backwards"), ("walk left slowly", "walk sideways to the left"),
                         ("slowly turn to the left", "turn left"), ("walk forward slowly", "walk"),
                         ("walk fast", "walk"), ("slow down", "walk slowly")):  # fmt: skip
        assert vocab.understand(typed).known == known, typed


def test_a_bounded_edit_distance_is_exact_up_to_its_bound():
    words = ["backwards", "bakwards", "walk", "wlak", "talks", "rightwards", "right", "raise", "riase", "", "ab"]
    for a in words:
        for b in words:
            d = edit_distance(a, b)
            for bound in (1, 2):
                assert edit_distance(a, b, bound) == (d if d <= bound else bound + 1) or (
                    d > bound and edit_distance(a, b, bound) > bound), (a, b, bound)
