// bf16 and fp16 model files (docs/precision.md): the export (fp32 unchanged,
// the linear layers' weights rounded to bf16 or fp16, per part), the
// loader's checks, the planner's refusal of a silent emulated fallback, and
// whole plans: a plan on a native kernel (avx512bf16; on aarch64 bfdot and
// fmlal) against the emulating reference path (the rounded values through
// the fp32 kernels) within a measured tolerance (fmlal: the same bits).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "kernels/isa.h"
#include "kernels/kernels.h"
#include "model/model_file.h"
#include "model/precision.h"
#include "schema/dfp_model_generated.h"
#include "tests/common/cases.h"
#include "tests/common/fp_case.h"
#include "tests/common/skip.h"

using namespace dfp;

namespace {

struct Source {
  Config c;
  Weights w;
};

Source golden(const std::string& name) {
  Source s;
  if (name == "fp_small") {
    s.c = test::fp_config();
    s.w = weights_from_state_dict(s.c, read_checkpoint(test::data("fp_small/model.pth"), s.c), "model.pth", nullptr);
  } else {
    const std::string dir = name == "dfp_demo" ? std::string(DFP_DEMO_DIR) : test::data(name);
    s.c = read_args_json(dir + "/args.json");
    s.w = weights_from_state_dict(s.c, read_checkpoint(dir + "/model.safetensors", s.c), "model.safetensors", nullptr);
  }
  return s;
}

std::vector<std::uint8_t> file_of(const Source& s, const std::string& precision) {
  WriteOptions o;
  o.precision = parse_precision(precision);
  return build_model_file(s.c, s.w, "test", nullptr, o);
}

std::shared_ptr<const Model> model_of(const Source& s, const std::string& precision) {
  const auto b = file_of(s, precision);
  return Model::from_bytes(b.data(), b.size(), precision + ".dfp");
}

std::string scene_file(const std::string& name, int i) {
  const std::string dir = name == "dfp_demo" ? std::string(DFP_DEMO_DIR) : test::data(name);
  return dir + "/scene_" + std::to_string(i) + ".npz";
}
NoiseTape tape_of(const std::string& name) {
  return test::read_noise_tape((name == "dfp_demo" ? std::string(DFP_DEMO_DIR) : test::data(name)) + "/noise.npz");
}

struct Deviation {
  double ade = 0, max = 0;
};
// Mean and largest distance (m) between two plans' ego points.
Deviation deviation(const Plan& a, const Plan& b) {
  REQUIRE(a.ego.size() == b.ego.size());
  Deviation d;
  for (std::size_t k = 0; k < a.ego.size(); ++k) {
    const double e = std::hypot(double(a.ego[k].x) - b.ego[k].x, double(a.ego[k].y) - b.ego[k].y);
    d.ade += e;
    d.max = std::max(d.max, e);
  }
  d.ade /= double(a.ego.size());
  return d;
}

// RMS of a - b over RMS of a - c: how far a is from b, in units of its distance to c.
double rms_ratio(const std::vector<float>& a, const std::vector<float>& b, const std::vector<float>& c) {
  REQUIRE(a.size() == b.size());
  REQUIRE(a.size() == c.size());
  double ab = 0, ac = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ab += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
    ac += (double(a[i]) - c[i]) * (double(a[i]) - c[i]);
  }
  return ac > 0 ? std::sqrt(ab / ac) : INFINITY;
}

Plan plan_with(const std::shared_ptr<const Model>& m, const std::string& name, int scene, int threads = 2,
               Trace* trace = nullptr, KernelPath kernels = KernelPath::automatic, std::string* kernel_path = nullptr) {
  PlannerOptions po;
  po.threads = threads;
  po.bf16_emulation = true;
  po.fp16_emulation = true;
  po.kernels = kernels;
  Planner p(m, po);
  if (kernel_path) *kernel_path = p.kernel_path();
  const NoiseTape tape = tape_of(name);
  PlanOptions o;
  o.noise = &tape;
  o.trace = trace;
  return p.plan(Scene::from_npz(scene_file(name, scene), m->config()), o);
}

const char* const kCases[] = {"dfp_small", "dp_small", "fp_small", "dfp_demo"};
// docs/precision.md: how much farther from the emulated path (on the avx512
// fp32 kernels) the avx512bf16 path may be than the emulated path on the
// avx2 fp32 kernels is, summed over the four scenes.
constexpr double kMaxSpreadFactor = 2.0;

}  // namespace

TEST_CASE("dfp-export --precision: fp32 is the file of before (schema 1); bf16 (schema 2) and fp16 (schema 3) round exactly the linear layers' weights; per part") {
  const Source s = golden("dfp_small");
  const auto plain = build_model_file(s.c, s.w, "test");
  CHECK(file_of(s, "fp32") == plain);
  CHECK(file_of(s, "encoder=fp32,decoder=fp32") == plain);
  auto f32 = ModelFile::from_bytes(plain.data(), plain.size(), "f32.dfp");
  CHECK(f32->schema_version() == 1);
  CHECK(precision_name(f32->precision()) == "fp32");
  std::map<std::string, Part> gemm;
  for (const GemmWeight& g : gemm_weights(s.c)) gemm.emplace(g.name, g.part);
  REQUIRE(gemm.size() > 20);
  for (const char* prec : {"bf16", "encoder=bf16", "decoder=bf16", "fp16", "decoder=fp16", "encoder=fp16,decoder=bf16"}) {
    CAPTURE(prec);
    const Precision want = parse_precision(prec);
    const auto b = file_of(s, prec);
    auto f = ModelFile::from_bytes(b.data(), b.size(), "reduced.dfp");
    CHECK(f->schema_version() == (want.any_f16() ? 3u : 2u));
    CHECK(f->precision() == want);
    int reduced = 0, wrong = 0;
    for (const TensorInfo& t : f->tensors()) {
      const auto g = gemm.find(t.name);
      const WeightType type = g != gemm.end() ? want.of(g->second) : WeightType::f32;
      const bool bf16 = type == WeightType::bf16, f16 = type == WeightType::f16;
      if (bf16 != (t.bf16 != nullptr) || f16 != (t.f16 != nullptr) || (type == WeightType::f32) != (t.data != nullptr)) {
        ++wrong;
        continue;
      }
      if (type == WeightType::f32) continue;
      ++reduced;
      const auto& src = s.w.at(t.name).data;
      for (std::size_t i = 0; i < src.size(); ++i)
        wrong += bf16 ? t.bf16[i] != kernels::bf16_from_float(src[i]) : t.f16[i] != kernels::f16_from_float(src[i]);
    }
    CHECK_MESSAGE(wrong == 0, wrong << " tensors or values not as --precision " << prec << " says");
    CHECK(reduced > 0);
  }
  CHECK_THROWS_WITH(parse_precision("fp8"), "--precision 'fp8': cannot read 'fp8' (expected fp32, bf16, fp16 or per part encoder=fp32|bf16|fp16,decoder=fp32|bf16|fp16)");
  CHECK(precision_name(parse_precision("encoder=fp16")) == "encoder=fp16,decoder=fp32");
  CHECK_THROWS_WITH(parse_precision("encoder=bf16,encoder=fp32"), "--precision 'encoder=bf16,encoder=fp32': part 'encoder' given twice");
}

TEST_CASE("loader: bf16 and f16 only for the linear layers' weights, only from schema 2 and 3, one type per part") {
  const Source s = golden("dfp_small");
  const auto good = file_of(s, "bf16");
  auto edit = [&](auto&& f) {
    std::vector<std::uint8_t> b = good;
    f(fb::GetMutableModel(b.data()));
    return b;
  };
  auto load = [](const std::vector<std::uint8_t>& b) { return ModelFile::from_bytes(b.data(), b.size(), "m.dfp"); };
  auto v1 = edit([](fb::Model* m) { m->mutate_schema_version(1); });
  CHECK_THROWS_WITH(load(v1), doctest::Contains("is bf16 in a schema version 1 file (bf16 tensors need version 2)"));
  // A norm's weight marked bf16.
  auto norm = edit([](fb::Model* m) {
    for (std::size_t i = 0; i < m->tensors()->size(); ++i) {
      auto* t = m->mutable_tensors()->GetMutableObject(flatbuffers::uoffset_t(i));
      if (t->name()->str() == "encoder.encoder.fusion.norm.weight") t->mutate_dtype(fb::DType::BF16);
    }
  });
  CHECK_THROWS_WITH(load(norm), "m.dfp: tensor 'encoder.encoder.fusion.norm.weight' has dtype bf16, expected f32 (only the linear layers' weights may be bf16 or f16)");
  // One decoder linear weight back to f32 (its bytes no longer match either).
  std::string first_decoder;
  for (const GemmWeight& g : gemm_weights(s.c))
    if (g.part == Part::decoder && first_decoder.empty()) first_decoder = g.name;
  auto mixed = edit([&](fb::Model* m) {
    for (std::size_t i = 0; i < m->tensors()->size(); ++i) {
      auto* t = m->mutable_tensors()->GetMutableObject(flatbuffers::uoffset_t(i));
      if (t->name()->str() == first_decoder) t->mutate_dtype(fb::DType::F32);
    }
  });
  CHECK_THROWS_WITH(load(mixed), doctest::Contains("of the same part (decoder) is bf16: expected one type for every linear weight of a part"));
  auto f16 = edit([&](fb::Model* m) {
    for (std::size_t i = 0; i < m->tensors()->size(); ++i) {
      auto* t = m->mutable_tensors()->GetMutableObject(flatbuffers::uoffset_t(i));
      if (t->name()->str() == first_decoder) t->mutate_dtype(fb::DType::F16);
    }
  });
  CHECK_THROWS_WITH(load(f16), ("m.dfp: tensor '" + first_decoder + "' is f16 in a schema version 2 file (f16 tensors need version 3)").c_str());
  // The same in a version-3 file: an f16 weight in a bf16 part.
  auto f16v3 = edit([&](fb::Model* m) {
    m->mutate_schema_version(3);
    for (std::size_t i = 0; i < m->tensors()->size(); ++i) {
      auto* t = m->mutable_tensors()->GetMutableObject(flatbuffers::uoffset_t(i));
      if (t->name()->str() == first_decoder) t->mutate_dtype(fb::DType::F16);
    }
  });
  CHECK_THROWS_WITH(load(f16v3), doctest::Contains("of the same part (decoder) is bf16: expected one type for every linear weight of a part"));
  // An fp16 file as version 2.
  std::vector<std::uint8_t> h = file_of(s, "fp16");
  fb::GetMutableModel(h.data())->mutate_schema_version(2);
  CHECK_THROWS_WITH(load(h), doctest::Contains("is f16 in a schema version 2 file (f16 tensors need version 3)"));
}

TEST_CASE("dfp-export --precision fp16: a weight outside the fp16 range is an error naming the tensor and the value") {
  Source s = golden("dfp_small");
  std::string name;
  for (const GemmWeight& g : gemm_weights(s.c))
    if (g.part == Part::decoder && name.empty()) name = g.name;
  s.w.at(name).data[3] = -70000.5f;
  WriteOptions o;
  o.precision = parse_precision("fp16");
  CHECK_THROWS_WITH(build_model_file(s.c, s.w, "test", nullptr, o),
                    ("tensor '" + name + "' value -70000.5 at flat index 3 is outside the fp16 range (largest 65504): export it as fp32 or bf16").c_str());
  o.precision = parse_precision("encoder=fp16");  // the decoder stays fp32: no error
  CHECK_NOTHROW(build_model_file(s.c, s.w, "test", nullptr, o));
  s.w.at(name).data[3] = 65504.0f;  // the largest fp16 itself is fine
  o.precision = parse_precision("fp16");
  CHECK_NOTHROW(build_model_file(s.c, s.w, "test", nullptr, o));
}

TEST_CASE("planner: a bf16 model bound for the emulated path is a named error unless the fallback is asked for") {
  const Source s = golden("dfp_small");
  kernels::force_bf16_path(kernels::Bf16Path::emulated);
  const auto m = model_of(s, "bf16");
  kernels::clear_forced_bf16_path();
  CHECK(m->precision() == "bf16");
  CHECK(std::string(m->bf16_path()) == "emulated");
  // Here (forced): on a CPU with AVX512-BF16 and the avx512 path active,
  // "... but the model was bound for the emulated path (force_bf16_path)".
  const std::string why = kernels::cpu_has_avx512bf16() ? "this CPU has AVX512-BF16 but the model was "
                                                        : "this CPU has no AVX512-BF16; available: ";
  CHECK_THROWS_WITH(Planner(m, PlannerOptions{}), doctest::Contains(("planner: model is bf16 (bf16); " + why).c_str()));
  CHECK_THROWS_WITH(Planner(m, PlannerOptions{}), doctest::Contains("PlannerOptions::bf16_emulation, dfp_planner_params.bf16_emulation or DFP_BF16=emulate"));
  PlannerOptions po;
  po.bf16_emulation = true;
  Planner p(m, po);
  CHECK(std::string(p.kernel_path()) == "generic");
  po.kernels = KernelPath::generated;
  CHECK_THROWS_WITH(Planner(m, po), "planner: model is bf16 (bf16): its weights are bound for the emulated bf16 path, which runs the generic kernel set only (the generated bf16 sets are avx512bf16); use KernelPath::generic or automatic");
  const auto f32 = model_of(s, "fp32");
  CHECK(f32->precision() == "fp32");
  CHECK(std::string(f32->bf16_path()) == "none");
  CHECK(model_of(s, "encoder=bf16")->precision() == "encoder=bf16,decoder=fp32");
}

TEST_CASE("bf16 plans, emulated: the plan moves off the fp32 plan, the same bits on 1 and 2 threads") {
  kernels::force_bf16_path(kernels::Bf16Path::emulated);
  for (const char* name : kCases) {
    CAPTURE(name);
    const Source s = golden(name);
    const auto m16 = model_of(s, "bf16"), m32 = model_of(s, "fp32");
    for (int i = 0; i < 4; ++i) {
      const Plan a = plan_with(m16, name, i, 2), b = plan_with(m16, name, i, 1), f = plan_with(m32, name, i);
      const Deviation d = deviation(a, b), df = deviation(a, f);
      CHECK_MESSAGE(d.max == 0.0, "1 and 2 threads differ by up to " << d.max << " m");
      CHECK_MESSAGE(df.ade > 0.0, "the bf16 plan is the fp32 plan: nothing was rounded");
      char line[200];
      std::snprintf(line, sizeof line, "%-9s scene %d: emulated bf16 vs fp32 ADE %.4f m, max %.4f m", name, i, df.ade, df.max);
      MESSAGE(line);
    }
  }
  kernels::clear_forced_bf16_path();
}

// Its own CTest entry (test_precision_avx512bf16): skipped without AVX512-BF16.
TEST_CASE("avx512bf16 plans: as close to the emulating reference path as two fp32 ISA paths' emulations are to each other") {
  if (!kernels::cpu_has_avx512bf16()) test::skip("this CPU has no AVX512-BF16: the avx512bf16 plans are not tested");
  for (const char* name : kCases) {
    CAPTURE(name);
    const Source s = golden(name);
    kernels::force_isa(kernels::Isa::avx512);
    kernels::force_bf16_path(kernels::Bf16Path::avx512bf16);
    const auto native = model_of(s, "bf16");
    kernels::force_bf16_path(kernels::Bf16Path::emulated);
    const auto emulated = model_of(s, "bf16");
    const auto f32 = model_of(s, "fp32");
    REQUIRE(std::string(native->bf16_path()) == "avx512bf16");
    REQUIRE(std::string(emulated->bf16_path()) == "emulated");
    // Per scene: the encoder's C, the first denoiser call's output (the
    // same inputs everywhere) and the plan, of the avx512bf16 path and of
    // the emulated path on the avx2 fp32 kernels, against the emulated path
    // on the avx512 ones; each over the same against fp32.
    double native_sum[3] = {}, spread_sum[3] = {};
    for (int i = 0; i < 4; ++i) {
      const std::uint64_t calls = kernels::bf16_calls(kernels::Bf16Path::avx512bf16);
      Trace ta, te, te2, tf;
      std::string path;
      const Plan a = plan_with(native, name, i, 2, &ta, KernelPath::automatic, &path), a1 = plan_with(native, name, i, 1);
      CHECK(kernels::bf16_calls(kernels::Bf16Path::avx512bf16) > calls);
      // The generated avx512bf16 set (the golden and demo sizes have one in a
      // build with DFP_KERNEL_BF16) gives the generic set's bits: the same
      // VDPBF16PS chain per output and the same fp32 ops around it.
      if (DFP_TEST_BF16_SETS) {
        CHECK(path == "dfp-codegen 3 (avx512bf16)");
        const Plan g = plan_with(native, name, i, 2, nullptr, KernelPath::generic);
        CHECK_MESSAGE(deviation(a, g).max == 0.0, "the generated avx512bf16 set and the generic set differ by up to "
                                                      << deviation(a, g).max << " m");
        CHECK(a.ego_norm == g.ego_norm);
        if (i == 0) {  // one part bf16: that part's blocks from the avx512bf16 set, the other's from the avx512 one
          kernels::force_bf16_path(kernels::Bf16Path::avx512bf16);
          for (const char* part : {"encoder=bf16", "decoder=bf16"}) {
            CAPTURE(part);
            const auto mp = model_of(s, part);
            std::string pp;
            const Plan pa = plan_with(mp, name, 0, 2, nullptr, KernelPath::automatic, &pp);
            const Plan pg = plan_with(mp, name, 0, 2, nullptr, KernelPath::generic);
            CHECK(pp == "dfp-codegen 3 (avx512bf16)");
            CHECK(pa.ego_norm == pg.ego_norm);
            CHECK(deviation(pa, a).ade > 0.0);  // not the all-bf16 plan
          }
          kernels::force_bf16_path(kernels::Bf16Path::emulated);
        }
      } else {
        CHECK(path == "generic");
      }
      const Plan e = plan_with(emulated, name, i, 2, &te), f = plan_with(f32, name, i, 2, &tf);
      kernels::force_isa(kernels::Isa::avx2);
      const Plan e2 = plan_with(emulated, name, i, 2, &te2);
      kernels::force_isa(kernels::Isa::avx512);
      const Deviation de = deviation(a, e), df = deviation(e, f), d1 = deviation(a, a1), d2 = deviation(e2, e);
      const double n3[3] = {rms_ratio(te.C, ta.C, tf.C), rms_ratio(te.u_out[0], ta.u_out[0], tf.u_out[0]), de.ade / df.ade};
      const double s3[3] = {rms_ratio(te.C, te2.C, tf.C), rms_ratio(te.u_out[0], te2.u_out[0], tf.u_out[0]), d2.ade / df.ade};
      for (int j = 0; j < 3; ++j) native_sum[j] += n3[j], spread_sum[j] += s3[j];
      char line[260];
      std::snprintf(line, sizeof line,
                    "%-9s scene %d, from the emulated path in units of its distance to fp32 (C, first call, plan ADE): "
                    "avx512bf16 %.3f %.3f %.3f, emulated on avx2 %.3f %.3f %.3f; ADE bf16 vs fp32 %.4f m, avx512bf16 vs emulated %.4f m (max %.4f)",
                    name, i, n3[0], n3[1], n3[2], s3[0], s3[1], s3[2], df.ade, de.ade, de.max);
      MESSAGE(line);
      CHECK_MESSAGE(d1.max == 0.0, "1 and 2 threads differ by up to " << d1.max << " m");
      if (std::string(name) == "dfp_demo") {  // trained: the whole plan in metres too
        CHECK_MESSAGE(de.ade <= 0.05, "ADE " << de.ade << " m against the emulating path, expected <= 0.05 m (docs/precision.md)");
        CHECK_MESSAGE(de.max <= 0.15, "max deviation " << de.max << " m against the emulating path, expected <= 0.15 m");
      }
    }
    const char* what[3] = {"encoder output C", "first denoiser call", "plan ADE"};
    for (int j = 0; j < 3; ++j)
      CHECK_MESSAGE(native_sum[j] <= kMaxSpreadFactor * spread_sum[j],
                    what[j] << ": the avx512bf16 path is " << native_sum[j] / 4 << " of the format's distance from the emulated path, "
                            << "the emulated path on avx2 " << spread_sum[j] / 4 << "; expected at most " << kMaxSpreadFactor << " times that");
  }
  kernels::clear_forced_bf16_path();
  kernels::force_isa(kernels::best_isa());
}

TEST_CASE("planner: an fp16 model bound for the emulated path is a named error unless the fallback is asked for") {
  const Source s = golden("dfp_small");
  kernels::force_f16_path(kernels::F16Path::emulated);
  const auto m = model_of(s, "fp16");
  kernels::clear_forced_f16_path();
  CHECK(m->precision() == "fp16");
  CHECK(std::string(m->fp16_path()) == "emulated");
  CHECK(std::string(m->bf16_path()) == "none");
  CHECK(m->schema_version() == 3);
#if DFP_ISA_AARCH64
  const std::string why = kernels::cpu_has_fhm() ? "this CPU has FEAT_FHM but the model was " : "this CPU has no FEAT_FHM (FMLAL); available: ";
#else
  const std::string why = "this build has no fp16 GEMM for this CPU (fp16 runs natively on aarch64 with FEAT_FHM); available: ";
#endif
  CHECK_THROWS_WITH(Planner(m, PlannerOptions{}), doctest::Contains(("planner: model is fp16 (fp16); " + why).c_str()));
  CHECK_THROWS_WITH(Planner(m, PlannerOptions{}), doctest::Contains("the emulated fp16 fallback, which runs only when asked for: PlannerOptions::fp16_emulation, dfp_planner_params.fp16_emulation or DFP_FP16=emulate"));
  PlannerOptions po;
  po.bf16_emulation = true;  // the bf16 one does not lift it
  CHECK_THROWS_WITH(Planner(m, po), doctest::Contains("planner: model is fp16 (fp16); "));
  po.fp16_emulation = true;
  Planner p(m, po);
  CHECK(std::string(p.kernel_path()) == "generic");
  po.kernels = KernelPath::generated;
  CHECK_THROWS_WITH(Planner(m, po), "planner: model is fp16 (fp16): the generated kernel sets are fp32 and avx512bf16 only; use KernelPath::generic or automatic");
  CHECK(model_of(s, "encoder=fp16")->precision() == "encoder=fp16,decoder=fp32");
}

TEST_CASE("fp16 plans, emulated: off the fp32 plan and closer to it than bf16's, the same bits on 1 and 2 threads") {
  kernels::force_bf16_path(kernels::Bf16Path::emulated);
  kernels::force_f16_path(kernels::F16Path::emulated);
  for (const char* name : kCases) {
    CAPTURE(name);
    const Source s = golden(name);
    const auto m16 = model_of(s, "fp16"), mb = model_of(s, "bf16"), m32 = model_of(s, "fp32");
    double ade16 = 0, adeb = 0;
    for (int i = 0; i < 4; ++i) {
      const Plan a = plan_with(m16, name, i, 2), b = plan_with(m16, name, i, 1), f = plan_with(m32, name, i);
      const Deviation d = deviation(a, b), df = deviation(a, f), db = deviation(plan_with(mb, name, i), f);
      CHECK_MESSAGE(d.max == 0.0, "1 and 2 threads differ by up to " << d.max << " m");
      CHECK_MESSAGE(df.ade > 0.0, "the fp16 plan is the fp32 plan: nothing was rounded");
      ade16 += df.ade, adeb += db.ade;
      char line[200];
      std::snprintf(line, sizeof line, "%-9s scene %d: emulated fp16 vs fp32 ADE %.4f m, max %.4f m (bf16: ADE %.4f m)", name, i,
                    df.ade, df.max, db.ade);
      MESSAGE(line);
    }
    // 11 significant bits against bf16's 8: docs/precision.md's measured ratios.
    CHECK_MESSAGE(ade16 < 0.5 * adeb, "fp16 plans " << ade16 / 4 << " m ADE from fp32 on average, bf16 " << adeb / 4 << " m");
  }
  kernels::clear_forced_f16_path();
  kernels::clear_forced_bf16_path();
}

// The aarch64 native paths, each its own CTest entry on aarch64 builds
// (test_precision_fmlal, test_precision_bfdot), skipped on a CPU without
// the instructions. `scenes`: the first scenes of each case (all four in
// the native test; fewer under qemu in CI, tests/runtime/CMakeLists.txt).
int arm_scenes() {
  const char* v = std::getenv("DFP_TEST_ARM_SCENES");
  return v && *v ? std::max(1, std::min(4, std::atoi(v))) : 4;
}

// fmlal sums are ref::linear_f16's bits, and the epilogue is the neon fp32
// gemm's own code: whole plans are the emulated path's bits on neon.
TEST_CASE("fmlal plans: the bits of the emulating reference path on the neon fp32 kernels") {
  if (!kernels::cpu_has_fhm()) test::skip("this CPU has no FEAT_FHM (FMLAL): the fmlal plans are not tested");
  for (const char* name : kCases) {
    CAPTURE(name);
    const Source s = golden(name);
    kernels::force_isa(kernels::best_isa());
    kernels::force_f16_path(kernels::F16Path::fmlal);
    const auto native = model_of(s, "fp16");
    kernels::force_f16_path(kernels::F16Path::emulated);
    const auto emulated = model_of(s, "fp16");
    REQUIRE(std::string(native->fp16_path()) == "fmlal");
    REQUIRE(std::string(emulated->fp16_path()) == "emulated");
    for (int i = 0; i < arm_scenes(); ++i) {
      const std::uint64_t calls = kernels::f16_calls(kernels::F16Path::fmlal);
      const Plan a = plan_with(native, name, i, 2), a1 = plan_with(native, name, i, 1);
      CHECK(kernels::f16_calls(kernels::F16Path::fmlal) > calls);
      const Plan e = plan_with(emulated, name, i, 2);
      const Deviation de = deviation(a, e), d1 = deviation(a, a1);
      CHECK_MESSAGE(de.max == 0.0, "scene " << i << ": fmlal and emulated plans differ by up to " << de.max << " m");
      CHECK_MESSAGE(d1.max == 0.0, "1 and 2 threads differ by up to " << d1.max << " m");
    }
  }
  kernels::clear_forced_f16_path();
}

// As the avx512bf16 plans above: BFDOT sums a pair its own way, so the
// plans are held to the spread of correct bf16 implementations (the emulated
// path on the scalar fp32 kernels against the one on neon), and on the
// trained demo model to metres.
TEST_CASE("bfdot plans: as close to the emulating reference path as two fp32 ISA paths' emulations are to each other") {
  if (!kernels::cpu_has_arm_bf16()) test::skip("this CPU has no FEAT_BF16 (BFDOT): the bfdot plans are not tested");
  const kernels::Isa neon = kernels::best_isa();
  for (const char* name : kCases) {
    CAPTURE(name);
    const Source s = golden(name);
    kernels::force_isa(neon);
    kernels::force_bf16_path(kernels::Bf16Path::bfdot);
    const auto native = model_of(s, "bf16");
    kernels::force_bf16_path(kernels::Bf16Path::emulated);
    const auto emulated = model_of(s, "bf16");
    const auto f32 = model_of(s, "fp32");
    REQUIRE(std::string(native->bf16_path()) == "bfdot");
    double native_sum = 0, spread_sum = 0;
    for (int i = 0; i < arm_scenes(); ++i) {
      const std::uint64_t calls = kernels::bf16_calls(kernels::Bf16Path::bfdot);
      const Plan a = plan_with(native, name, i, 2), a1 = plan_with(native, name, i, 1);
      CHECK(kernels::bf16_calls(kernels::Bf16Path::bfdot) > calls);
      const Plan e = plan_with(emulated, name, i, 2), f = plan_with(f32, name, i, 2);
      kernels::force_isa(kernels::Isa::scalar);
      const Plan e2 = plan_with(emulated, name, i, 2);
      kernels::force_isa(neon);
      const Deviation de = deviation(a, e), df = deviation(e, f), d1 = deviation(a, a1), d2 = deviation(e2, e);
      native_sum += de.ade / df.ade, spread_sum += d2.ade / df.ade;
      char line[220];
      std::snprintf(line, sizeof line,
                    "%-9s scene %d: plan ADE from the emulated path in units of its distance to fp32: bfdot %.3f, "
                    "emulated on scalar %.3f; bf16 vs fp32 %.4f m, bfdot vs emulated %.4f m (max %.4f)",
                    name, i, de.ade / df.ade, d2.ade / df.ade, df.ade, de.ade, de.max);
      MESSAGE(line);
      CHECK_MESSAGE(d1.max == 0.0, "1 and 2 threads differ by up to " << d1.max << " m");
      if (std::string(name) == "dfp_demo") {
        CHECK_MESSAGE(de.ade <= 0.05, "ADE " << de.ade << " m against the emulating path, expected <= 0.05 m (docs/precision.md)");
        CHECK_MESSAGE(de.max <= 0.15, "max deviation " << de.max << " m against the emulating path, expected <= 0.15 m");
      }
    }
    CHECK_MESSAGE(native_sum <= kMaxSpreadFactor * spread_sum,
                  "plan ADE: bfdot " << native_sum << " of the format's distance from the emulated path (summed), the emulated "
                                     << "path on scalar " << spread_sum << "; expected at most " << kMaxSpreadFactor << " times that");
  }
  kernels::clear_forced_bf16_path();
  kernels::force_isa(kernels::best_isa());
}

// Trace::blocks, dfp-accuracy's SQNR per block: every block's output in the
// order they run, the same plan with and without it (the first call runs
// off the by-branch split while it records: the same bits), on the three
// architectures.
TEST_CASE("trace: every block's output, recorded without changing the plan") {
  for (const char* name : {"dfp_small", "dp_small", "fp_small"}) {
    CAPTURE(name);
    const Source s = golden(name);
    const auto m = model_of(s, "fp32");
    const Config& c = m->config();
    Trace t;
    const Plan a = plan_with(m, name, 1, 2, &t), b = plan_with(m, name, 1, 2);
    CHECK(a.ego_norm == b.ego_norm);
    std::vector<std::string> want;
    if (c.arch == Arch::fp) {
      want = {"encoder.agents", "encoder.statics", "encoder.lanes", "encoder.C", "route.r"};
      for (int i = 0; i < c.decoder_depth; ++i) want.push_back("decoder.block." + std::to_string(i));
      want.push_back("decoder.x1");
    } else {
      want = {"encoder.agents", "encoder.statics", "encoder.lanes"};
      for (int i = 0; i < c.encoder_depth; ++i) want.push_back("encoder.fusion." + std::to_string(i));
      want.insert(want.end(), {"encoder.C", "route.r"});
      for (int i = 0; i < c.decoder_depth; ++i) want.push_back("denoiser.block." + std::to_string(i));
      want.push_back("denoiser.final_layer");
    }
    std::vector<std::string> got;
    for (const auto& blk : t.blocks) got.push_back(blk.name);
    CHECK(got == want);
    REQUIRE(t.blocks.size() == want.size());
    // C and r are Trace::C and r.
    for (const auto& blk : t.blocks) {
      CAPTURE(blk.name);
      CHECK(!blk.out.empty());
      if (blk.name == "encoder.C") CHECK(blk.out == t.C);
      if (blk.name == "route.r") CHECK(blk.out == t.r);
    }
  }
}
