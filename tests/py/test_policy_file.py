"""A shipped ccdrl policy file loads with Python's `safetensors` package and has the documented
tensor names, shapes, dtypes and metadata (run by tests/shipped_policies.rs as
`.venv-test/bin/python tests/py/test_policy_file.py` after scripts/install-test-deps.sh)."""
import json
import pathlib

from safetensors import safe_open

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHAPES = {
    "actor.l1.weight": [64, 12], "actor.l1.bias": [64],
    "actor.l2.weight": [64, 64], "actor.l2.bias": [64],
    "actor.head.weight": [8, 64], "actor.head.bias": [8],
    "critic.l1.weight": [64, 12], "critic.l1.bias": [64],
    "critic.l2.weight": [64, 64], "critic.l2.bias": [64],
    "critic.head.weight": [1, 64], "critic.head.bias": [1],
    "obs_norm.mean": [12], "obs_norm.var": [12],
}


WIDTH = {"paper12": 12, "rotors20": 20, "ff15": 15}


def shape(name, variant):
    # The first layer and the observation statistics have the variant's width.
    d = WIDTH[variant]
    s = SHAPES[name]
    if name.endswith("l1.weight"):
        return [64, d]
    if name.startswith("obs_norm"):
        return [d]
    return s


def test_every_shipped_policy_loads_with_the_documented_tensors_and_metadata():
    files = sorted((ROOT / "config" / "policies").glob("mode*.safetensors"))
    files += sorted((ROOT / "config" / "policies" / "paper12").glob("mode*.safetensors"))
    files += sorted((ROOT / "config" / "policies" / "robust").glob("mode*.safetensors"))
    assert files, "no shipped policies"
    for f in files:
        with safe_open(str(f), framework="numpy") as st:
            assert set(SHAPES) <= set(st.keys())
            variant = st.metadata().get("obs_variant", "paper12")
            # The default set `ff15`, the paper's set `paper12`, the robust set `rotors20`.
            assert variant == {"robust": "rotors20", "paper12": "paper12"}.get(f.parent.name, "ff15"), f
            for name in SHAPES:
                t = st.get_tensor(name)
                assert list(t.shape) == shape(name, variant), (f, name)
                assert str(t.dtype) == ("float64" if name.startswith("obs_norm") else "float32")
            md = st.metadata()
            assert md["format"] == "ccdrl-policy/1"
            mode = int(md["mode"])
            assert f.name == f"mode{mode:02d}.safetensors"
            arms = json.loads(md["arms"])
            bits = mode - 1
            assert arms == [0.25 if bits >> (3 - i) & 1 else 0.15 for i in range(4)]
            assert float(md["eval_reward"]) > 0
            json.loads(md["hyperparameters"])


if __name__ == "__main__":
    test_every_shipped_policy_loads_with_the_documented_tensors_and_metadata()
    n = len(list((ROOT / "config" / "policies").glob("mode*.safetensors")))
    r = len(list((ROOT / "config" / "policies" / "robust").glob("mode*.safetensors")))
    print(f"{n} policy files ok, {r} robust")
