"""distill.weights / distill.model / distill.train: the numpy forward pass against torch and a
brute-force convolution, the weights file and its one-line errors, and training on a tiny
synthetic dataset whose classes are visible (a bright bar: direction; the prompt's motion
word: speed): it learns them, splits by episode, is deterministic, never overwrites."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

torch = pytest.importorskip("torch")

from vlm_social_nav.distill.features import (  # noqa: E402
    DIRECTIONS,
    SPEEDS,
    StudentInputConfig,
    image_input,
    prompt_input,
    prompt_size,
)
from vlm_social_nav.distill.weights import (  # noqa: E402
    FORMAT,
    ConvLayer,
    StudentInference,
    StudentNetConfig,
    conv2d,
    load_student,
    read_student,
    save_student,
)
from vlm_social_nav.io import InputError  # noqa: E402
from vlm_social_nav.social.prompt import build_prompt  # noqa: E402

try:
    import vlm_social_nav.distill.dataset  # noqa: F401
except ImportError:  # until helper distill-data's reader is merged: the manifest read plainly

    def _read_manifest(dir):
        lines = (Path(dir) / "manifest.jsonl").read_text().splitlines()
        samples = [types.SimpleNamespace(**json.loads(line)) for line in lines if line.strip()]
        for s in samples:
            s.labelled = s.direction is not None and s.speed is not None
        return samples

    def _load_image(dir, sample):
        return np.asarray(iio.imread(Path(dir) / sample.image))

    _stub = types.ModuleType("vlm_social_nav.distill.dataset")
    _stub.read_manifest = _read_manifest
    _stub.load_image = _load_image
    sys.modules["vlm_social_nav.distill.dataset"] = _stub

from vlm_social_nav.distill.model import StudentNet, arrays_of  # noqa: E402
from vlm_social_nav.distill.train import (  # noqa: E402
    TrainConfig,
    agreement_report,
    class_weights,
    split_episodes,
    train,
)

# --- the numpy forward pass ---------------------------------------------------------------


def naive_conv(x: np.ndarray, w: np.ndarray, b: np.ndarray, stride: int) -> np.ndarray:
    """Brute-force 2-D convolution (cross-correlation, zero padding k // 2), output by output."""
    C, H, W = x.shape
    n_out, _, k, _ = w.shape
    p = k // 2
    xp = np.zeros((C, H + 2 * p, W + 2 * p))
    xp[:, p : p + H, p : p + W] = x
    Ho, Wo = (H + 2 * p - k) // stride + 1, (W + 2 * p - k) // stride + 1
    out = np.zeros((n_out, Ho, Wo))
    for o in range(n_out):
        for i in range(Ho):
            for j in range(Wo):
                patch = xp[:, i * stride : i * stride + k, j * stride : j * stride + k]
                out[o, i, j] = float(np.sum(patch * w[o])) + b[o]
    return out


@pytest.mark.parametrize(("k", "stride", "h", "w"), [(3, 2, 7, 9), (5, 2, 8, 6), (3, 1, 5, 5)])
def test_conv2d_equals_a_brute_force_convolution(k, stride, h, w):
    """The im2col convolution equals the loop above, odd and even sizes, strides 1 and 2."""
    rng = np.random.default_rng(k * 10 + h)
    x = rng.standard_normal((2, 3, h, w))
    weight, bias = rng.standard_normal((4, 3, k, k)), rng.standard_normal(4)
    got = conv2d(x, weight, bias, stride)
    for i in range(2):
        # float64 both ways: only summation order differs (~1e-15 relative)
        np.testing.assert_allclose(got[i], naive_conv(x[i], weight, bias, stride), atol=1e-12)


def test_numpy_forward_equals_the_torch_forward():
    """StudentInference.logits == StudentNet.forward on random weights and inputs, for the
    default architecture and a non-square one with odd sizes."""
    configs = [
        StudentNetConfig(),
        StudentNetConfig(
            inputs=StudentInputConfig(image_width=37, image_height=23, people=1),
            convs=[ConvLayer(channels=5, kernel=3, stride=1), ConvLayer(channels=7, kernel=5)],
            hidden=9,
        ),
    ]
    for config in configs:
        torch.manual_seed(3)
        net = StudentNet(config).eval()
        rng = np.random.default_rng(4)
        h, w = config.inputs.image_height, config.inputs.image_width
        images = rng.random((5, 3, h, w), dtype=np.float32)
        prompts = rng.random((5, prompt_size(config.inputs)), dtype=np.float32)
        with torch.no_grad():
            want = net(torch.from_numpy(images), torch.from_numpy(prompts))
        got = StudentInference(config, arrays_of(net)).logits(images, prompts)
        for g, t in zip(got, want, strict=True):
            # float32 sums of a few hundred products of size ~0.1-1 in another order: the
            # rounding is ~1e-7 relative per term, well under 1e-5 absolute on logits of ~0.1-1
            np.testing.assert_allclose(g, t.numpy(), rtol=0, atol=1e-5)


# --- the weights file ---------------------------------------------------------------------

TINY = StudentNetConfig(
    inputs=StudentInputConfig(image_width=16, image_height=12, people=1, speed_slots=2),
    convs=[ConvLayer(channels=6, kernel=3, stride=2), ConvLayer(channels=8, kernel=3, stride=2)],
    hidden=24,
)


def random_arrays(config: StudentNetConfig, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {k: rng.standard_normal(s).astype(np.float32) for k, s in config.weight_shapes().items()}


def test_weights_file_round_trip_under_any_suffix(tmp_path):
    """A `.pt` name holds the npz format, at exactly that path (np.savez adds no `.npz`)."""
    arrays = random_arrays(TINY)
    path = tmp_path / "student.pt"
    save_student(path, TINY, arrays, {"note": "x"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["student.pt"]
    config, got, meta = read_student(path)
    assert config == TINY and meta == {"note": "x"}
    assert set(got) == set(arrays)
    for name in arrays:
        np.testing.assert_array_equal(got[name], arrays[name])


def test_a_file_from_before_the_track_slots_reads_with_them_off(tmp_path):
    """A config written before `StudentInputConfig.tracks` existed has no such key: it reads
    as tracks = 0 (its arrays fit that), not as today's default, which would not fit."""
    old = TINY.model_copy(update={"inputs": TINY.inputs.model_copy(update={"tracks": 0})})
    arrays = random_arrays(old)
    path = tmp_path / "old.npz"
    save_student(path, old, arrays, {})
    with np.load(path) as data:
        content = {k: data[k] for k in data.files}
    config = json.loads(str(content["__config__"]))
    del config["inputs"]["tracks"]
    content["__config__"] = np.array(json.dumps(config))
    np.savez(path, **content)
    assert StudentInputConfig().tracks > 0  # today's default
    got, _, _ = read_student(path)
    assert got == old and got.inputs.tracks == 0
    not_json = tmp_path / "not_json.npz"
    np.savez(not_json, **{**content, "__config__": np.array("{oops")})
    one_line_error(not_json, "its config is not JSON")


def one_line_error(path: Path, match: str) -> str:
    with pytest.raises(InputError, match=match) as info:
        load_student(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message, message
    return message


def test_missing_corrupt_and_foreign_files_are_one_line_errors_naming_the_file(tmp_path):
    """Each bad file: an InputError whose one line names it and says what is wrong."""
    one_line_error(tmp_path / "none.npz", "do not exist")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip file")
    one_line_error(corrupt, "cannot be read")
    text = tmp_path / "text.npz"
    text.write_text("hello")
    one_line_error(text, "cannot be read")
    untagged = tmp_path / "untagged.npz"
    np.savez(untagged, a=np.zeros(3))
    one_line_error(untagged, "no format tag")
    bc = tmp_path / "bc.npz"  # the BC baseline's weights: another format tag
    np.savez(bc, __format__=np.array("vsn-bc-1"), __config__=np.array("{}"), __meta__="{}")
    one_line_error(bc, "format 'vsn-bc-1'")


def test_other_architecture_is_a_one_line_error_naming_the_file_and_the_array(tmp_path):
    """Arrays of one architecture under another's config; a missing array; a NaN weight; a
    config field out of range."""
    other = TINY.model_copy(update={"hidden": 25})
    path = tmp_path / "other.npz"
    arrays = random_arrays(TINY)
    with open(path, "wb") as f:  # written by hand: save_student itself refuses the mismatch
        np.savez(
            f,
            __format__=np.array(FORMAT),
            __config__=np.array(other.model_dump_json()),
            __meta__=np.array("{}"),
            **arrays,
        )
    message = one_line_error(path, "another architecture")
    assert "fc.weight" in message and "(24, " in message and "(25, " in message

    missing = tmp_path / "missing.npz"
    with open(missing, "wb") as f:
        partial = {k: v for k, v in arrays.items() if k != "speed.bias"}
        np.savez(
            f,
            __format__=np.array(FORMAT),
            __config__=np.array(TINY.model_dump_json()),
            __meta__=np.array("{}"),
            **partial,
        )
    assert "speed.bias" in one_line_error(missing, "another architecture")

    nan = tmp_path / "nan.npz"
    broken = dict(arrays)
    broken["fc.bias"] = broken["fc.bias"].copy()
    broken["fc.bias"][3] = np.nan
    with open(nan, "wb") as f:
        np.savez(
            f,
            __format__=np.array(FORMAT),
            __config__=np.array(TINY.model_dump_json()),
            __meta__=np.array("{}"),
            **broken,
        )
    one_line_error(nan, "fc.bias holds NaN")

    bad_config = tmp_path / "bad_config.npz"
    config_json = json.loads(TINY.model_dump_json())
    config_json["hidden"] = 0
    with open(bad_config, "wb") as f:
        np.savez(
            f,
            __format__=np.array(FORMAT),
            __config__=np.array(json.dumps(config_json)),
            __meta__=np.array("{}"),
            **arrays,
        )
    one_line_error(bad_config, "bad config field 'hidden'")


def test_save_refuses_arrays_of_another_architecture(tmp_path):
    """save_student checks the shapes too: nothing is written."""
    with pytest.raises(InputError, match="another architecture"):
        save_student(
            tmp_path / "x.npz", TINY.model_copy(update={"hidden": 3}), random_arrays(TINY), {}
        )
    assert not list(tmp_path.iterdir())


# --- training -----------------------------------------------------------------------------

FRAME_H, FRAME_W = 24, 32  # a frame twice the net's 16x12 input
MOTION_SPEED = {  # the speed class each prompt's motion word stands for in the toy data
    "standing": "stop",
    "walking toward you": "slow down",
    "walking away from you": "speed up",
}


def toy_sample(rng: np.random.Generator) -> tuple[np.ndarray, str, str, str]:
    """A dark noisy frame with a bright bar in the left, middle or right third (-> direction)
    and a prompt whose motion word (or no people section) gives the speed."""
    direction = DIRECTIONS[int(rng.integers(3))]
    image = rng.integers(0, 60, (FRAME_H, FRAME_W, 3), dtype=np.uint8)
    third = DIRECTIONS.index(direction)  # left, straight, right = columns 0-9, 10-20, 21-31
    start = int(rng.integers(third * 11, third * 11 + 7))
    image[:, start : start + 4] = 230
    choice = int(rng.integers(4))
    if choice == 3:
        prompt, speed = build_prompt(0.3, 0.0), "constant"
    else:
        word = list(MOTION_SPEED)[choice]
        people = ["- 1 person", f"- {rng.uniform(1, 5):.1f} m ahead, {word}"]
        prompt, speed = build_prompt(0.3, 0.0, people=people), MOTION_SPEED[word]
    return image, prompt, direction, speed


def write_toy_dataset(folder: Path, scenarios=("a", "b", "c"), episodes=4, per_episode=12):
    """DIR/manifest.jsonl (DistillSample's fields exactly) and DIR/images/*.png."""
    rng = np.random.default_rng(123)
    (folder / "images").mkdir(parents=True)
    lines = []
    for scenario in scenarios:
        for seed in range(episodes):
            episode = f"{scenario}-s{seed:04d}"
            for q in range(per_episode):
                image, prompt, direction, speed = toy_sample(rng)
                sid = f"{episode}-q{q:03d}"
                iio.imwrite(folder / "images" / f"{sid}.png", image)
                sample = {
                    "id": sid,
                    "episode": episode,
                    "scenario": scenario,
                    "seed": seed,
                    "t": float(q),
                    "image": f"images/{sid}.png",
                    "prompt": prompt,
                    "v": 0.3,
                    "w": 0.0,
                    "cues": ["person"],
                    "teacher": "toy",
                    "answer": f"Move {direction} with {speed}",
                    "direction": direction,
                    "speed": speed,
                    "scene": None,
                }
                lines.append(json.dumps(sample, sort_keys=True))
    (folder / "manifest.jsonl").write_text("\n".join(lines) + "\n")
    return folder


TOY_TRAIN = TrainConfig(
    epochs=40,
    batch_size=16,
    lr=1e-2,
    dropout=0.0,
    shift_px=0,
    val_scenarios=["c"],
    val_fraction=0.25,
    threads=1,
    net=TINY,
)


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """The toy dataset and one training run on it (scenario c held out, 2 of 8 episodes)."""
    folder = write_toy_dataset(tmp_path_factory.mktemp("toy"))
    out = folder.parent / "student.npz"
    lines: list[str] = []
    report = train(folder, out, TOY_TRAIN, progress=lines.append)
    return folder, out, report, lines


def test_training_learns_visible_classes_on_held_out_scenarios_and_seeds(toy):
    """Held-out agreement >= 90 % (the classes are plain to see), and the numpy inference of
    the written file agrees with the true labels as often as the report says."""
    folder, out, report, lines = toy
    assert report["samples"] == {"labelled": 144, "train": 72, "val": 72}  # 6 / 6 episodes
    assert report["val_held_out_scenarios"]["n"] == 48  # all of c: 4 x 12
    assert report["val_held_out_seeds"]["n"] == 24  # round(0.25 * 8) = 2 episodes x 12
    assert report["val_held_out_scenarios"]["agreement"] >= 0.9
    assert report["val_held_out_seeds"]["agreement"] >= 0.9
    model = load_student(out)
    manifest = [json.loads(line) for line in (folder / "manifest.jsonl").read_text().splitlines()]
    hits = [
        model(iio.imread(folder / s["image"]), s["prompt"]) == (s["direction"], s["speed"])
        for s in manifest
        if s["scenario"] == "c"
    ]
    assert np.mean(hits) == pytest.approx(report["val_held_out_scenarios"]["agreement"])
    assert read_student(out)[2] == json.loads(json.dumps(report))  # the report is the meta
    assert lines[0] == "144 labelled samples: 72 train, 72 val"
    assert any(line.startswith("epoch 40/40: loss") for line in lines)


def test_report_counts_per_val_scenario_and_class(toy):
    """The per-scenario rows cover the val samples; the confusion rows sum to each class's n."""
    _, _, report, _ = toy
    rows = report["per_val_scenario"]
    assert sum(r["n"] for r in rows.values()) == report["samples"]["val"]
    assert rows["c"]["n"] == 48
    # headline numbers only per scenario (c is the one held out: its row is that report's)
    assert set(rows["c"]) == {"n", "agreement", "direction", "speed"}
    held = report["val_held_out_scenarios"]
    assert [rows["c"][k] for k in ("agreement", "direction", "speed")] == [
        held[k] for k in ("agreement", "direction", "speed")
    ]
    val = report["val"]
    for head, names in (("direction", DIRECTIONS), ("speed", SPEEDS)):
        for name in names:
            row = val["confusion"][head][name]
            assert sum(row.values()) == val["per_class"][head][name]["n"]


def test_same_seed_same_weights_other_seed_other_weights(toy, tmp_path):
    """Two runs with one seed give identical arrays (bytes); another seed does not."""
    folder, out, _, _ = toy
    again = tmp_path / "again.npz"
    train(folder, again, TOY_TRAIN)
    a, b = read_student(out)[1], read_student(again)[1]
    assert all(a[k].tobytes() == b[k].tobytes() for k in a)
    other = tmp_path / "other.npz"
    train(folder, other, TOY_TRAIN.model_copy(update={"seed": 1, "epochs": 1}))
    assert any(a[k].tobytes() != read_student(other)[1][k].tobytes() for k in a)


def test_frame_dropout_blanks_a_seeded_share_of_the_frames(toy, tmp_path, monkeypatch):
    """frame_dropout 0.5: about half the frames the net sees in training are all zeros (a
    seeded draw: the same run twice sees the same), none with frame_dropout 0."""
    import vlm_social_nav.distill.train as train_module

    seen: list[list[bool]] = []
    real = train_module.StudentNet.forward

    def forward(self, images, prompts):
        if self.training:
            seen[-1].extend(bool(x) for x in (images.flatten(1).abs().sum(1) == 0))
        return real(self, images, prompts)

    monkeypatch.setattr(train_module.StudentNet, "forward", forward)
    for dropout in (0.5, 0.5, 0.0):
        seen.append([])
        quick = TOY_TRAIN.model_copy(update={"epochs": 2, "frame_dropout": dropout})
        train(toy[0], tmp_path / f"f{len(seen)}.npz", quick)
    assert len(seen[0]) == 2 * 72 and seen[0] == seen[1]
    assert 0.35 < np.mean(seen[0]) < 0.65
    assert not any(seen[2])  # the toy frames are never all black by themselves


def test_training_refuses_to_overwrite_unless_asked(toy, tmp_path):
    """An existing output is left as it was (ValueError naming it); overwrite replaces it."""
    folder = toy[0]
    out = tmp_path / "student.pt"
    out.write_bytes(b"keep me")
    quick = TOY_TRAIN.model_copy(update={"epochs": 1})
    with pytest.raises(ValueError, match="exists") as info:
        train(folder, out, quick)
    assert str(out) in str(info.value) and "\n" not in str(info.value)
    assert out.read_bytes() == b"keep me"
    train(folder, out, quick, overwrite=True)
    assert read_student(out)[0] == TINY
    assert sorted(p.name for p in tmp_path.iterdir()) == ["student.pt"]  # no temp file left


def test_training_on_two_folders_counts_their_episodes_apart(toy, tmp_path):
    """Two datasets train as one, an episode named by its folder too: two copies of the toy
    folder (the same episode names) hold 2 x 8 episodes of a and b, round(0.25 * 16) = 4 of
    them val, and 2 x 4 episodes of c, all val; samples 2 x 144."""
    folder = toy[0]
    report = train(
        [folder, folder], tmp_path / "two.npz", TOY_TRAIN.model_copy(update={"epochs": 1})
    )
    assert report["samples"] == {"labelled": 288, "train": 144, "val": 144}
    assert report["episodes"] == {"train": 12, "val": 12}
    assert report["dataset"] == f"{folder}, {folder}"


def test_val_dirs_only_validate(toy, tmp_path):
    """A folder given as `val_dirs` trains nothing: its scenarios are held out whole. The toy
    folder without c trains (a, b: 8 episodes, 2 of them val), a folder of c alone validates
    (4 episodes, all val), as if c were a val scenario of one folder."""
    folder = toy[0]
    manifest = [json.loads(x) for x in (folder / "manifest.jsonl").read_text().splitlines()]
    parts = {}
    for name, keep in (
        ("ab", lambda s: s["scenario"] != "c"),
        ("c", lambda s: s["scenario"] == "c"),
    ):
        part = tmp_path / name
        (part / "images").mkdir(parents=True)
        lines = [json.dumps(s, sort_keys=True) for s in manifest if keep(s)]
        (part / "manifest.jsonl").write_text("\n".join(lines) + "\n")
        for s in manifest:
            if keep(s):
                (part / s["image"]).write_bytes((folder / s["image"]).read_bytes())
        parts[name] = part
    quick = TOY_TRAIN.model_copy(update={"epochs": 1, "val_scenarios": []})
    report = train(parts["ab"], tmp_path / "v.npz", quick, val_dirs=[parts["c"]])
    assert report["samples"] == {"labelled": 144, "train": 72, "val": 72}
    assert report["val_scenarios"] == ["c"] and report["val_held_out_scenarios"]["n"] == 48
    assert report["val_held_out_seeds"]["n"] == 24
    assert report["config"]["val_scenarios"] == ["c"]


def test_training_names_an_unknown_val_scenario(toy, tmp_path):
    """A held-out scenario the dataset lacks is an error, not an empty validation set."""
    with pytest.raises(ValueError, match=r"val_scenarios \['zzz'\]"):
        train(toy[0], tmp_path / "x.npz", TOY_TRAIN.model_copy(update={"val_scenarios": ["zzz"]}))
    assert not (tmp_path / "x.npz").exists()


def test_split_never_puts_an_episode_on_both_sides():
    """Every held-out scenario's samples are val; round(fraction * n) of the other episodes
    are val whole; the split depends on the seed only through the draw."""
    rng = np.random.default_rng(7)
    scenarios, episodes = [], []
    for scenario in ("a", "b", "c", "d"):
        for seed in range(5):
            for _ in range(int(rng.integers(1, 6))):
                scenarios.append(scenario)
                episodes.append(f"{scenario}-s{seed}")
    order = rng.permutation(len(scenarios))  # samples in any order
    scenarios = [scenarios[i] for i in order]
    episodes = [episodes[i] for i in order]
    for seed in range(4):
        config = TrainConfig(val_scenarios=["b"], val_fraction=0.2, seed=seed)
        fit, val = split_episodes(scenarios, episodes, config)
        assert sorted([*fit, *val]) == list(range(len(scenarios)))
        fit_eps = {episodes[i] for i in fit}
        val_eps = {episodes[i] for i in val}
        assert not fit_eps & val_eps
        assert {episodes[i] for i in range(len(scenarios)) if scenarios[i] == "b"} <= val_eps
        # 15 episodes of a, c, d: round(0.2 * 15) = 3 of them held out besides b's 5
        assert len(val_eps) == 5 + 3
        assert "b" not in {scenarios[i] for i in fit}


def test_class_weights_by_hand():
    """labels 0, 0, 0, 1 of 3 classes (class 2 absent): N / (K * n) over the K = 2 present."""
    got = class_weights(np.array([0, 0, 0, 1]), 3, 1.0)
    np.testing.assert_allclose(got, [4 / (2 * 3), 4 / (2 * 1), 1.0], rtol=1e-6)
    np.testing.assert_allclose(class_weights(np.array([0, 0, 0, 1]), 3, 0.0), [1, 1, 1])
    half = class_weights(np.array([0, 0, 0, 1]), 3, 0.5)
    np.testing.assert_allclose(half, [(2 / 3) ** 0.5, 2**0.5, 1.0], rtol=1e-6)


def test_agreement_report_by_hand():
    """4 samples: direction right 3 of 4, speed right 3 of 4, both 2 of 4."""
    true_dir, pred_dir = np.array([0, 1, 2, 2]), np.array([0, 1, 0, 2])
    true_speed, pred_speed = np.array([3, 3, 0, 1]), np.array([3, 0, 0, 1])
    r = agreement_report(true_dir, true_speed, pred_dir, pred_speed)
    assert (r["n"], r["agreement"], r["direction"], r["speed"]) == (4, 0.5, 0.75, 0.75)
    assert r["confusion"]["direction"]["right"] == {"left": 1, "straight": 0, "right": 1}
    assert r["confusion"]["speed"]["stop"] == {
        "slow down": 1,
        "speed up": 0,
        "constant": 0,
        "stop": 1,
    }
    assert r["per_class"]["direction"]["right"] == {"n": 2, "recall": 0.5}
    assert r["per_class"]["speed"]["constant"] == {"n": 0, "recall": None}
    # pairs: left/stop ok, straight/stop wrong speed, right/slow down wrong direction,
    # right/speed up ok
    assert r["per_class"]["pair"] == {
        "left / stop": {"n": 1, "agreement": 1.0},
        "straight / stop": {"n": 1, "agreement": 0.0},
        "right / slow down": {"n": 1, "agreement": 0.0},
        "right / speed up": {"n": 1, "agreement": 1.0},
    }
    empty = agreement_report(*(np.array([], dtype=int),) * 4)
    assert empty["n"] == 0 and empty["agreement"] is None


def test_image_and_prompt_inputs_of_a_toy_sample_have_the_net_sizes():
    """The toy frame (24x32) shrinks to TINY's 12x16 input; the prompt to its vector."""
    image, prompt, _, _ = toy_sample(np.random.default_rng(0))
    assert image_input(image, TINY.inputs).shape == (3, 12, 16)
    assert prompt_input(prompt, TINY.inputs).shape == (prompt_size(TINY.inputs),)
