// The C API over dfp::Planner (runtime/dfp.h).
#include <cstring>
#include <exception>

#include "model/io/error.h"
#include "runtime/dfp.h"
#include "runtime/planner.h"

struct dfp_model {
  std::shared_ptr<const dfp::Model> m;
};
struct dfp_planner {
  std::unique_ptr<dfp::Planner> p;
  dfp::Plan last;
};
struct dfp_scene {
  dfp::Scene s;
};

namespace {

void set_err(char* err, std::size_t n, const char* msg) {
  if (!err || n == 0) return;
  std::strncpy(err, msg, n - 1);
  err[n - 1] = '\0';
}

template <class F>
auto guard(char* err, std::size_t n, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::exception& e) {
    set_err(err, n, e.what());
  } catch (...) {
    set_err(err, n, "unknown error");
  }
  return decltype(f())(-1);
}

int copy_points(const std::vector<dfp::TrajectoryPoint>& src, dfp_point* out, int capacity) {
  if (capacity < int(src.size())) return -1;
  for (std::size_t i = 0; i < src.size(); ++i) out[i] = {src[i].t, src[i].x, src[i].y, src[i].heading};
  return int(src.size());
}

dfp::PlanOptions options(const dfp_plan_params* p) {
  dfp::PlanOptions o;
  if (p) {
    o.cfg_weight = p->cfg_weight;
    o.history_anneal_beta = p->history_anneal_beta;
    o.init_noise_std = p->init_noise_std;
    o.steps = p->steps;
    o.seed = p->seed;
  }
  return o;
}

}  // namespace

extern "C" {

dfp_model* dfp_model_load(const char* path, char* err, std::size_t err_size) {
  dfp_model* r = nullptr;
  guard(err, err_size, [&] {
    if (!path) throw dfp::Error("dfp_model_load: path is NULL");
    r = new dfp_model{dfp::Model::load(path)};
    return 0;
  });
  return r;
}
void dfp_model_free(dfp_model* model) { delete model; }
int dfp_model_arch(const dfp_model* m) { return m->m->config().arch == dfp::Arch::dfp ? DFP_ARCH_DFP : DFP_ARCH_DP; }
int dfp_model_future_len(const dfp_model* m) { return m->m->config().future_len; }
int dfp_model_neighbors(const dfp_model* m) {
  return m->m->config().arch == dfp::Arch::dp ? m->m->config().predicted_neighbor_num : 0;
}

dfp_planner_params dfp_planner_default_params(void) { return dfp_planner_params{2}; }

dfp_planner* dfp_planner_new(const dfp_model* model, dfp_planner_params params, char* err, std::size_t err_size) {
  dfp_planner* r = nullptr;
  guard(err, err_size, [&] {
    if (!model) throw dfp::Error("dfp_planner_new: model is NULL");
    dfp::PlannerOptions o;
    o.threads = params.threads;
    r = new dfp_planner{std::make_unique<dfp::Planner>(model->m, o), {}};
    return 0;
  });
  return r;
}
void dfp_planner_free(dfp_planner* planner) { delete planner; }

dfp_plan_params dfp_plan_default_params(const dfp_model* model) {
  const auto& s = model->m->config().sampler;
  return dfp_plan_params{s.cfg_weight, s.history_anneal_beta, s.init_noise_std, s.steps, 0};
}

dfp_scene* dfp_scene_new(void) { return new dfp_scene{}; }
dfp_scene* dfp_scene_load_npz(const dfp_model* model, const char* path, char* err, std::size_t err_size) {
  dfp_scene* r = nullptr;
  guard(err, err_size, [&] {
    if (!model || !path) throw dfp::Error("dfp_scene_load_npz: model or path is NULL");
    r = new dfp_scene{dfp::Scene::from_npz(path, model->m->config())};
    return 0;
  });
  return r;
}
int dfp_scene_set(dfp_scene* scene, const char* key, const float* data, const int64_t* shape, int ndim, char* err,
                  std::size_t err_size) {
  return guard(err, err_size, [&] {
    if (!scene || !key || (!data && ndim > 0) || (!shape && ndim > 0) || ndim < 0 || ndim > 8)
      throw dfp::Error("dfp_scene_set: bad arguments (NULL pointer or ndim outside 0 .. 8)");
    std::vector<std::int64_t> sh(shape, shape + ndim);
    std::int64_t n = 1;
    for (auto d : sh) {
      if (d < 0) throw dfp::Error(std::string("dfp_scene_set: key '") + key + "': negative dimension");
      n *= d;
    }
    scene->s.set(key, data, std::size_t(n), shape, std::size_t(ndim));
    return 0;
  });
}
void dfp_scene_free(dfp_scene* scene) { delete scene; }

int dfp_encode(dfp_planner* planner, const dfp_scene* scene, char* err, std::size_t err_size) {
  return guard(err, err_size, [&] {
    if (!planner || !scene) throw dfp::Error("dfp_encode: planner or scene is NULL");
    planner->p->encode(scene->s);
    return 0;
  });
}

int dfp_denoise(dfp_planner* planner, const dfp_plan_params* params, dfp_point* out, int capacity, char* err,
                std::size_t err_size) {
  return guard(err, err_size, [&] {
    if (!planner || !out) throw dfp::Error("dfp_denoise: planner or out is NULL");
    planner->p->denoise(options(params), planner->last);
    const int n = copy_points(planner->last.ego, out, capacity);
    if (n < 0)
      throw dfp::Error("dfp_denoise: capacity " + std::to_string(capacity) + " is smaller than the " +
                       std::to_string(planner->last.ego.size()) + " trajectory points");
    return n;
  });
}

int dfp_neighbor_trajectory(const dfp_planner* planner, int i, dfp_point* out, int capacity) {
  if (!planner || !out || i < 0 || std::size_t(i) >= planner->last.neighbors.size()) return -1;
  return copy_points(planner->last.neighbors[std::size_t(i)], out, capacity);
}

int dfp_plan(dfp_planner* planner, const dfp_scene* scene, const dfp_plan_params* params, dfp_point* out,
             int capacity, char* err, std::size_t err_size) {
  if (dfp_encode(planner, scene, err, err_size) != 0) return -1;
  return dfp_denoise(planner, params, out, capacity, err, err_size);
}

}  // extern "C"
