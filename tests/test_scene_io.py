import json

import pytest

from common.scene_io import SceneFormatError, read_frames, write_frames
from tests.conftest import dataset


def _write(tmp_path, records):
    path = tmp_path / "f.jsonl"
    path.write_text("\n".join(r if isinstance(r, str) else json.dumps(r) for r in records) + "\n")
    return path


GOOD = {
    "frame": "a",
    "people": [{"id": "1", "x": 0, "y": 0, "theta": 0, "theta_body": 0.5}, {"id": "2", "x": 1, "y": 0, "theta": 3.0}],
    "groups": [["1", "2"]],
}


def test_round_trip_keeps_optional_keys(tmp_path):
    frames = read_frames(_write(tmp_path, [GOOD]))
    out = tmp_path / "out.jsonl"
    write_frames(out, frames)
    assert read_frames(out) == frames
    assert frames[0].people[0].theta_body == 0.5


def test_body_orientation_needs_theta_body(tmp_path):
    with pytest.raises(SceneFormatError, match=r"f.jsonl:1: .*person 2 has no theta_body"):
        read_frames(_write(tmp_path, [GOOD]), orientation="body")


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda r: "{not json", r":1: bad JSON"),
        (lambda r: {k: v for k, v in r.items() if k != "people"}, "missing key 'people'"),
        (lambda r: {**r, "people": [{**r["people"][0], "x": float("nan")}, r["people"][1]]}, "'x' is not finite"),
        (lambda r: {**r, "people": [r["people"][0], r["people"][0]]}, "duplicate person id '1'"),
        (lambda r: {**r, "groups": [["1", "9"]]}, "member '9' is not among people"),
        (lambda r: {**r, "groups": [["1", "2"], ["2", "1"]]}, "person '2' is in two groups"),
        (lambda r: {**r, "groups": [["1"]]}, "fewer than 2 members"),
    ],
)
def test_errors_name_file_line_and_problem(tmp_path, mutate, message):
    bad = mutate(GOOD)
    text = bad if isinstance(bad, str) else json.dumps(bad, allow_nan=True)
    path = _write(tmp_path, [GOOD | {"frame": "ok"}, text])
    with pytest.raises(SceneFormatError, match=r"f\.jsonl:2") as info:
        read_frames(path)
    assert message.strip(":1") in str(info.value) or message in str(info.value)


@pytest.mark.shared_data
def test_reads_every_shared_dataset():
    for name in ("salsa_ps", "salsa_cpp", "cocktail_party", "coffeebreak"):
        frames = read_frames(dataset(name))
        assert frames and all(len(f.people) >= 2 for f in frames)
