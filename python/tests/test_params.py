"""`uam.Params`: defaults, files, attributes, `replace`, errors."""

import pickle

import numpy as np
import pytest

import uam


def test_default_equals_the_shipped_file(repo):
    loaded = uam.Params.load(repo / "params" / "default.toml")
    assert loaded == uam.Params.default()
    assert uam.Params() == uam.Params.default()


def test_fields_read_as_attributes_by_table_and_flat():
    p = uam.Params.default()
    assert p.gravity == 9.81
    assert p.base.mass == 2.0 and p.base_mass == 2.0
    assert p.arm.link1.length == 0.15 and p.arm_link1_length == 0.15
    assert p.rotors.thrust_max == 10.0
    np.testing.assert_array_equal(p.arm.joint_offset, [0.0, 0.0, -0.1])
    np.testing.assert_array_equal(p.joints.torque_limit, [1.0, 1.0])
    assert p.base.inertia.shape == (3, 3) and p.base.inertia[2, 2] == 0.0248
    assert p.total_mass == pytest.approx(2.1, abs=1e-15)
    # Every dotted name reads, and `to_dict` holds the same values.
    d = p.to_dict()
    for name in uam.Params.fields():
        value = p
        node = d
        for part in name.split("."):
            value = getattr(value, part)
            node = node[part]
        np.testing.assert_array_equal(value, node)
    with pytest.raises(AttributeError, match="no parameter `base.weight`"):
        p.base.weight


def test_replace_gives_a_checked_copy():
    p = uam.Params.default()
    q = p.replace(base_mass=2.5, arm={"link1": {"length": 0.2}}, **{"rotors.thrust_max": 12})
    assert (q.base.mass, q.arm.link1.length, q.rotors.thrust_max) == (2.5, 0.2, 12.0)
    assert p.base.mass == 2.0 and p != q
    assert q.replace() == q
    inertia = np.diag([0.02, 0.02, 0.03])
    r = p.replace(base_inertia=inertia, joints_torque_limit=(2, 3))
    np.testing.assert_array_equal(r.base.inertia, inertia)
    np.testing.assert_array_equal(r.joints.torque_limit, [2.0, 3.0])


def test_replace_refuses_broken_rules_naming_each_field():
    p = uam.Params.default()
    with pytest.raises(uam.InputError) as e:
        p.replace(base_mass=-1.0, arm_link1_com=0.5)
    assert isinstance(e.value, ValueError)
    text = str(e.value)
    assert "field `base.mass`: value -1 must be a finite number > 0" in text
    assert "field `arm.link1.com`: value 0.5 must lie on the link" in text
    assert [pr["field"] for pr in e.value.problems] == ["base.mass", "arm.link1.com"]
    with pytest.raises(uam.InputError, match="must be symmetric"):
        p.replace(base_inertia=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(uam.InputError, match="finite"):
        p.replace(gravity=float("nan"))


def test_replace_refuses_unknown_names_and_shapes():
    p = uam.Params.default()
    with pytest.raises(uam.InputError, match="unknown parameter `base.weight`"):
        p.replace(base_weight=1.0)
    with pytest.raises(ValueError, match="3x3"):
        p.replace(base_inertia=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="shape"):
        p.replace(arm_joint_offset=[0.0, 0.0])
    with pytest.raises(ValueError, match="a number"):
        p.replace(base_mass="heavy")
    with pytest.raises(ValueError, match="is a table"):
        p.replace(base=2.0)


def test_bad_file_names_file_line_and_field(repo, tmp_path):
    text = (repo / "params" / "default.toml").read_text()
    bad = text.replace("mass = 2.0", "mass = -2.0", 1)
    path = tmp_path / "p.toml"
    path.write_text(bad)
    line = 1 + bad.splitlines().index(
        next(l for l in bad.splitlines() if l.startswith("mass = -2.0"))
    )
    with pytest.raises(uam.InputError) as e:
        uam.Params.load(path)
    assert f"{path}:{line}:8: field `base.mass`: value -2 must be a finite number > 0" in str(e.value)
    (pr,) = e.value.problems
    assert (pr["file"], pr["line"], pr["field"]) == (str(path), line, "base.mass")
    # From text: the same checks; an unknown key is named with its position.
    with pytest.raises(uam.InputError, match=r"<params>:\d+:\d+: field `base.mas`"):
        uam.Params.from_toml(text.replace("[base]\n", "[base]\nmas = 1\n"))
    assert uam.Params.from_toml(text) == uam.Params.default()


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(uam.InputError, match="file does not exist"):
        uam.Params.load(tmp_path / "nope.toml")


def test_pickles_exactly():
    q = uam.Params.default().replace(base_mass=2.0 + 1e-13)
    assert pickle.loads(pickle.dumps(q)) == q
