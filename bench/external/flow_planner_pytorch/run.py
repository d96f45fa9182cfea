#!/usr/bin/python3
"""Time the OFFICIAL Flow Planner PyTorch inference on this machine.

Optional external baseline for issue 17 (not part of the product, the build or
the tests; nothing in CMake, ctest or tools/setup calls it). See README.md
beside this file for what it needs and what is shimmed.

One "plan" is the upstream planner's call, `FlowMatchingCore.inference(model,
data, use_cfg=True, cfg_weight=...)` -> `FlowPlanner.forward_inference`: input
normalisation, CFG scene masking (batch repeated x2), the encoder, the
flow_matching ODESolver (torchdiffeq midpoint, 4 steps = 8 evaluations, both
CFG branches in one batch of 2), chunk assembly and de-normalisation, starting
from scene tensors (nuPlan map/agent feature extraction is not timed).

    python3 run.py --upstream /tmp/fp_upstream --threads 1,2 --plans 10
    python3 run.py --upstream /tmp/fp_upstream --check-golden ../shared/golden/fp_small
"""
import argparse
import importlib
import importlib.util
import json
import math
import os
import platform
import statistics
import sys
import time
import types

# --------------------------------------------------------------------------
# Paths of the upstream checkouts (git archives of the commits in README.md).


def setup_paths(a):
    up = a.upstream
    d = {
        "flow_planner": a.flow_planner or os.path.join(up, "Flow-Planner"),
        "flow_matching": a.flow_matching or os.path.join(up, "flow_matching"),
        "torchdiffeq": a.torchdiffeq or os.path.join(up, "torchdiffeq"),
        "einops": a.einops or os.path.join(up, "einops"),
        "timm": a.timm or os.path.join(up, "timm"),
    }
    for k, p in d.items():
        if not os.path.isdir(p):
            sys.exit(f"run.py: {k} checkout not found at {p} (see README.md)")
    # einops, flow_matching, torchdiffeq and Flow-Planner are imported as the
    # packages they are; timm only through its two layer files (below).
    for k in ("einops", "torchdiffeq", "flow_matching", "flow_planner"):
        sys.path.insert(0, d[k])
    return d


# --------------------------------------------------------------------------
# Shims. None of them touches the model's arithmetic.


def install_shims(paths):
    import torch

    shims = []
    # 1. torch.func (torch >= 2.0). flow_matching/path/__init__.py imports
    #    geodesic.py, which does `from torch.func import jvp, vmap`; Flow
    #    Planner uses AffineProbPath/CondOTScheduler, never GeodesicProbPath,
    #    so the two names are only needed at import time. Use functorch's
    #    (torch 1.13's home of the same functions) when present, else stubs
    #    that raise if ever called.
    try:
        import torch.func  # noqa: F401
    except ImportError:
        mod = types.ModuleType("torch.func")
        try:
            import functorch

            mod.jvp, mod.vmap = functorch.jvp, functorch.vmap
            shims.append("torch.func -> functorch.{jvp,vmap} (import only; used by GeodesicProbPath, not by Flow Planner)")
        except ImportError:

            def _missing(*_a, **_k):
                raise RuntimeError("torch.func is not available in this torch; Flow Planner never calls it")

            mod.jvp = mod.vmap = _missing
            shims.append("torch.func: stub jvp/vmap that raise if called (import only; used by flow_matching's "
                         "GeodesicProbPath, never by Flow Planner)")
        sys.modules["torch.func"] = mod
        torch.func = mod

    # 2. timm.layers.{Mlp, DropPath}: timm's own files layers/mlp.py (+ its
    #    relative imports grn.py, helpers.py) and layers/drop.py, executed
    #    unchanged from the timm checkout, but without timm/__init__.py and
    #    timm/layers/__init__.py, which import torchvision, huggingface_hub
    #    and the whole model zoo (not available here, not used by Flow Planner).
    troot = os.path.join(paths["timm"], "timm")
    timm = types.ModuleType("timm")
    timm.__path__ = [troot]
    layers = types.ModuleType("timm.layers")
    layers.__path__ = [os.path.join(troot, "layers")]
    sys.modules["timm"], sys.modules["timm.layers"] = timm, layers
    timm.layers = layers
    mlp = importlib.import_module("timm.layers.mlp")
    drop = importlib.import_module("timm.layers.drop")
    layers.Mlp, layers.DropPath = mlp.Mlp, drop.DropPath
    shims.append("timm.layers: Mlp and DropPath loaded from timm's own layers/mlp.py and layers/drop.py "
                 "(unchanged), bypassing timm's package __init__ (torchvision, huggingface_hub)")
    return shims


def instantiate(node):
    """Minimal stand-in for hydra.utils.instantiate (Hydra is not packaged
    for this Debian): builds `_target_` nodes depth-first, children before
    parents, passing every other key as a keyword argument; nodes without
    `_target_` are passed as plain dicts/lists (Hydra's `_convert_: all`).
    `node` must already be resolved (OmegaConf.to_container(resolve=True))."""
    if isinstance(node, dict):
        built = {k: instantiate(v) for k, v in node.items() if k not in ("_target_", "_convert_", "_recursive_")}
        if "_target_" not in node:
            return built
        mod, _, name = node["_target_"].rpartition(".")
        return getattr(importlib.import_module(mod), name)(**built)
    if isinstance(node, list):
        return [instantiate(v) for v in node]
    return node


# --------------------------------------------------------------------------
# Config: a run's .hydra/config.yaml, or the repo's published one composed the
# way Hydra composes flow_planner_standard.yaml's defaults for the keys the
# model reads (model, normalization_stats, data.dataset, device).


def load_config(a, paths):
    from omegaconf import OmegaConf

    if a.config:
        cfg = OmegaConf.load(a.config)
    else:
        s = os.path.join(paths["flow_planner"], "flow_planner", "script")
        cfg = OmegaConf.create({
            "model": OmegaConf.load(os.path.join(s, "model", "flow_planner.yaml")),
            "normalization_stats": OmegaConf.load(os.path.join(s, "normalization_stats", "waypoints_norm_stats.yaml")),
            "data": {"dataset": OmegaConf.load(os.path.join(s, "data", "dataset", "nuplan_data.yaml"))},
        })
    cfg.device = "cpu"
    # FlowPlanner's constructor defaults to device='cuda' and its published
    # config does not set it (only the decoder gets ${device}); forward_inference
    # makes its CFG flags on self.device. Set the constructor argument, as a
    # Hydra override `model.device=cpu` would.
    cfg.model.device = "cpu"
    return cfg


def build_model(a, cfg):
    import torch
    from omegaconf import OmegaConf

    torch.manual_seed(a.seed)  # random init = the modules' own initialisers
    model = instantiate(OmegaConf.to_container(cfg.model, resolve=True))
    if a.weights:
        # the nuPlan planner's rule (flow_planner/planner.py initialize())
        sd = torch.load(a.weights, map_location="cpu")
        sd = sd["ema_state_dict"] if "ema_state_dict" in sd else sd.get("model", sd)
        sd = {k[len("module."):]: v for k, v in sd.items() if k.startswith("module.")}
        model.load_state_dict(sd)
    from flow_planner.core.flow_matching_core import FlowMatchingCore

    core = FlowMatchingCore(input_aug=None, device="cpu")  # inference() never reads input_aug
    model.eval()
    return model, core


# --------------------------------------------------------------------------
# Scenes.


def worst_case_scene(A=32, T=21, S=5, L=70, P=20, R=25, Q=20, seed=1):
    """The C++ runtime's bundled worst case (runtime/core/scene.cpp
    Scene::worst_case, same xorshift stream): every agent, object, lane and
    route point valid. DP keys."""
    import numpy as np

    M = (1 << 64) - 1
    st = [(seed * 0x9E3779B97F4A7C15 + 7) & M]

    def uni():
        s = st[0]
        s ^= (s << 13) & M
        s ^= s >> 7
        s ^= (s << 17) & M
        st[0] = s
        return float(s >> 11) * (1.0 / 9007199254740992.0)

    ag = np.zeros((A, T, 11), np.float32)
    for i in range(A):
        x0 = -30 + 60 * uni()
        y0 = -12 + 24 * uni()
        v = 2 + 10 * uni()
        h = 0.3 * (uni() - 0.5)
        for t in range(T):
            dt = -0.1 * (T - 1 - t)
            ag[i, t, :8] = [x0 + v * math.cos(h) * dt, y0 + v * math.sin(h) * dt, math.cos(h), math.sin(h),
                            v * math.cos(h), v * math.sin(h), 2.0, 4.5]
            ag[i, t, 8 + i % 3] = 1.0
    so = np.zeros((S, 10), np.float32)
    for i in range(S):
        so[i, 0] = 5 + 40 * uni()
        so[i, 1] = -8 + 16 * uni()
        so[i, 2] = so[i, 4] = so[i, 5] = 1.0
        so[i, 6 + i % 4] = 1.0

    def lanes(n, ln, spacing):
        out = np.zeros((n, ln, 12), np.float32)
        for i in range(n):
            for p in range(ln):
                y = spacing * (i % 7 - 3)
                x = -20 + 80.0 * (i // 7) / max(1, n // 7) + 2.0 * p
                out[i, p, :8] = [x, y, 2.0, 0.0, 0.0, 1.75, 0.0, -1.75]
                out[i, p, 8 + i % 4] = 1.0
        return out

    sl = np.full((L, 1), 13.9, np.float32)
    has = np.array([[float(i % 5 != 0)] for i in range(L)], np.float32)
    return {"neighbor_agents_past": ag, "static_objects": so, "lanes": lanes(L, P, 3.5), "lanes_speed_limit": sl,
            "lanes_has_speed_limit": has, "route_lanes": lanes(R, Q, 3.5)}


def to_sample(scene, cfg):
    """DP-key scene -> the upstream NuPlanDataSample (batched, B = 1). The
    ego arrays are in Flow Planner's layout (ego_past 14, ego_current 16
    features, as its data processor writes them); the network does not read
    them (with_ego_history false) but the observation normaliser does."""
    import numpy as np
    import torch
    from flow_planner.data.dataset.nuplan import NuPlanDataSample

    A = int(cfg.model.neighbor_num)
    T = scene["neighbor_agents_past"].shape[1]
    ego_past = np.zeros((T, 14), np.float32)
    ego_past[:, 0] = [-0.8 * (T - 1 - t) for t in range(T)]
    ego_past[:, 2] = 1.0
    ego_cur = np.zeros(16, np.float32)
    ego_cur[2], ego_cur[4] = 1.0, 8.0
    if "ego_current_state" in scene:
        e = np.asarray(scene["ego_current_state"], np.float32).reshape(-1)[:16]
        ego_cur[: e.shape[0]] = e
    R = scene["route_lanes"].shape[0]

    def t(x, dtype=torch.float32):
        return torch.from_numpy(np.ascontiguousarray(x)).to(dtype).unsqueeze(0)

    return NuPlanDataSample(
        batched=True,
        ego_past=t(ego_past), ego_current=t(ego_cur),
        neighbor_past=t(scene["neighbor_agents_past"][:A]),
        lanes=t(scene["lanes"]), lanes_speedlimit=t(scene["lanes_speed_limit"]),
        lanes_has_speedlimit=t(scene["lanes_has_speed_limit"], torch.bool),
        routes=t(scene["route_lanes"]),
        routes_speedlimit=t(np.zeros((R, 1), np.float32)),
        routes_has_speedlimit=t(np.zeros((R, 1), np.float32), torch.bool),
        map_objects=t(scene["static_objects"]),
    )


def load_npz(path):
    import numpy as np

    z = np.load(path)
    return {k: z[k] for k in z.files}


# --------------------------------------------------------------------------


def plan(model, core, data, cfg_weight):
    return core.inference(model, data, use_cfg=True, cfg_weight=cfg_weight)


def check_golden(a, paths):
    """Run the official code on a golden case's weights, scenes and noise tape
    and compare with the case's recorded official output and float64 reference."""
    import numpy as np
    import torch

    a.config = os.path.join(a.check_golden, "config.yaml")
    a.weights = os.path.join(a.check_golden, "model.pth")
    cfg = load_config(a, paths)
    model, core = build_model(a, cfg)
    tape = torch.from_numpy(np.load(os.path.join(a.check_golden, "noise.npz"))["x_init"])
    gold = np.load(os.path.join(a.check_golden, "golden.npz"))
    real_randn = torch.randn

    def randn(*shape, **kw):  # the forward_inference x_init draw -> the tape
        shp = tuple(shape[0]) if len(shape) == 1 and isinstance(shape[0], (tuple, list, torch.Size)) else shape
        if tuple(shp[1:]) == tuple(tape.shape):
            return tape.unsqueeze(0).expand(shp[0], *tape.shape).clone()
        return real_randn(*shape, **kw)

    out = {}
    i = 0
    while os.path.exists(os.path.join(a.check_golden, f"scene_{i}.npz")):
        data = to_sample(load_npz(os.path.join(a.check_golden, f"scene_{i}.npz")), cfg)
        torch.randn = randn
        try:
            with torch.no_grad():
                traj = plan(model, core, data, float(cfg.model.cfg_weight)).reshape(-1, 4).numpy()
        finally:
            torch.randn = real_randn
        off = gold[f"scene_{i}/official_traj"].reshape(-1, 4)
        ref = gold[f"scene_{i}/traj"].reshape(-1, 4)
        out[f"scene_{i}"] = {"max_abs_vs_recorded_official_m": float(np.abs(traj - off).max()),
                             "max_abs_vs_float64_reference_m": float(np.abs(traj - ref).max())}
        i += 1
    return out


def loaded_blas():
    """The BLAS torch's libtorch_cpu resolved libblas.so.3 to (Debian's
    python3-torch is built with BLAS_INFO=generic: whatever the libblas.so.3
    alternative points at; the reference BLAS is ~10x slower than OpenBLAS)."""
    libs = set()
    with open("/proc/self/maps") as f:
        for line in f:
            p = line.split()[-1]
            if ("blas" in p or "lapack" in p) and "scipy" not in p:
                libs.add(os.path.realpath(p))
    return sorted(libs)


def blas_core():
    """OpenBLAS's own report of the kernels it picked (openblas_get_corename,
    openblas_get_config) and the environment that steers it (OPENBLAS_CORETYPE
    pins an older core type), for each loaded library that has them."""
    import ctypes
    out = {"env": {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS") or k.startswith("OMP_")}}
    for p in loaded_blas():
        try:
            lib = ctypes.CDLL(p)
            lib.openblas_get_corename.restype = ctypes.c_char_p
            lib.openblas_get_config.restype = ctypes.c_char_p
            out[p] = {"corename": lib.openblas_get_corename().decode(), "config": lib.openblas_get_config().decode()}
        except (OSError, AttributeError):
            pass
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--upstream", default=os.environ.get("FP_UPSTREAM", "/tmp/fp_upstream"),
                   help="folder holding Flow-Planner/ flow_matching/ torchdiffeq/ einops/ timm/ (env FP_UPSTREAM)")
    for k in ("flow_planner", "flow_matching", "torchdiffeq", "einops", "timm"):
        p.add_argument("--" + k.replace("_", "-"), dest=k, help=f"path of the {k} checkout (default: under --upstream)")
    p.add_argument("--config", help="a run's .hydra/config.yaml (default: the repo's published model config)")
    p.add_argument("--weights", help="checkpoint .pth (default: random init, the modules' own initialisers)")
    p.add_argument("--scene", help="scene .npz in DP keys (default: the C++ runtime's worst-case scene)")
    p.add_argument("--threads", default="1,2", help="comma-separated torch.set_num_threads values")
    p.add_argument("--plans", type=int, default=10, help="timed plans per thread count")
    p.add_argument("--warmup", type=int, default=3, help="untimed plans per thread count")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--autograd", action="store_true",
                   help="do not wrap plans in torch.no_grad() (the nuPlan planner does not; its ODE solver disables grad itself)")
    p.add_argument("--check-golden", help="a golden case folder (shared/golden/fp_small): verify the official code runs right")
    p.add_argument("--json", help="also write the JSON here")
    p.add_argument("--write-scene", help="write the scene used (DP keys) to this .npz and exit "
                   "(dfp-plan --scene on it must plan what --worst-case plans)")
    a = p.parse_args()

    if a.write_scene:
        import numpy as np

        np.savez(a.write_scene, **worst_case_scene())
        return
    paths = setup_paths(a)
    import torch

    torch.set_num_interop_threads(1)
    shims = install_shims(paths)
    import numpy as np

    res = {"torch": torch.__version__, "python": platform.python_version(), "numpy": np.__version__,
           "shims": shims, "paths": paths}
    cf = os.path.join(a.upstream, "COMMITS.txt")
    if os.path.exists(cf):
        res["upstream_commits"] = open(cf).read().split("\n")[:-1]
    res["blas"] = loaded_blas()
    if a.check_golden:
        res["golden"] = check_golden(a, paths)
    else:
        cfg = load_config(a, paths)
        model, core = build_model(a, cfg)
        scene = load_npz(a.scene) if a.scene else worst_case_scene(
            A=int(cfg.model.neighbor_num), S=int(cfg.model.static_num), L=int(cfg.model.lane_num))
        data = to_sample(scene, cfg)
        m = cfg.model
        res["model"] = {
            "D": int(m.model_decoder.hidden_dim), "E": int(m.model_encoder.encoder_hidden_dim),
            "depth": int(m.model_decoder.depth), "heads": int(m.model_decoder.heads),
            "chunks": (int(m.future_len) - int(m.action_overlap)) // (int(m.action_len) - int(m.action_overlap)),
            "sample_steps": int(m.flow_ode.sample_steps), "sample_method": str(m.flow_ode.sample_method),
            "cfg": True, "cfg_weight": float(m.flow_ode.cfg_weight),
            "parameters": sum(x.numel() for x in model.parameters()),
            "weights": a.weights or f"random init, torch.manual_seed({a.seed})",
            "scene": a.scene or "worst case (runtime/core/scene.cpp Scene::worst_case, seed 1)",
        }
        grad = torch.enable_grad if a.autograd else torch.no_grad
        res["no_grad"] = not a.autograd
        res["threads"] = {}
        for nt in [int(x) for x in a.threads.split(",")]:
            torch.set_num_threads(nt)
            torch.manual_seed(a.seed)
            ms = []
            with grad():
                for k in range(a.warmup + a.plans):
                    t0 = time.perf_counter()
                    out = plan(model, core, data, float(m.cfg_weight))
                    t1 = time.perf_counter()
                    if k >= a.warmup:
                        ms.append((t1 - t0) * 1e3)
            assert tuple(out.shape[-2:]) == (int(m.future_len), 4) and torch.isfinite(out).all()
            res["threads"][str(nt)] = {
                "torch_threads": torch.get_num_threads(), "plans": len(ms),
                "median_ms": statistics.median(ms), "p90_ms": float(np.percentile(ms, 90)),
                "min_ms": min(ms), "max_ms": max(ms), "samples_ms": [round(x, 3) for x in ms],
            }
            print(f"threads {nt}: median {res['threads'][str(nt)]['median_ms']:.1f} ms, "
                  f"p90 {res['threads'][str(nt)]['p90_ms']:.1f} ms over {len(ms)} plans", file=sys.stderr)
        res["load_average"] = os.getloadavg()
    res["blas"] = loaded_blas()
    res["blas_core"] = blas_core()
    s = json.dumps(res, indent=1)
    print(s)
    if a.json:
        with open(a.json, "w") as f:
            f.write(s + "\n")


if __name__ == "__main__":
    main()
