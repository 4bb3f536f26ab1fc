// The MTRNN training pass's per-step work, fused (see mtrnn.py, class BPTT, for the equations).
//
// Each step is one matmul (ATen, on every thread) and then one pass over the batch rows that does
// all of that step's element-wise work while the row is in cache: in forward the leaky integrator,
// the softmax of every SOM group, its log, the cross-entropy, the feedback-rate mix and the next
// context activities; in backward the loss gradient, the adjoint's leak and the softmax and sigmoid
// derivatives. Unfused, the same step is a dozen tensor ops, each a pass over memory from Python.
//
// Built at first use by torch.utils.cpp_extension (mtrnn_lang/kernel.py); the Python pass in
// mtrnn.py computes the same and is what tests compare this against.
#include <torch/extension.h>
#include <ATen/Parallel.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace {

// exp for float, vectorisable: e^x = 2^n e^r with |r| <= ln 2 / 2 (Cephes' expf polynomial, 1-2 ulp).
// n is rounded by adding and taking away 1.5 * 2^23, which vectorises (std::floor needs -fno-trapping-math);
// the build must not allow reassociation (no -ffast-math).
inline float fast_exp(float x) {
  x = x < -87.0f ? -87.0f : (x > 88.0f ? 88.0f : x);   // e^x stays a normal float; NaN passes through
  const float n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f;
  const float r = x - n * 0.693359375f + n * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  int32_t bits;
  std::memcpy(&bits, &p, 4);
  bits += static_cast<int32_t>(n) << 23;
  std::memcpy(&p, &bits, 4);
  return p;
}
inline double fast_exp(double x) { return std::exp(x); }

// torch.lerp's formula, so that a weight of 1 gives the end exactly.
template <typename T>
inline T lerp(T start, T end, T weight) {
  return std::abs(weight) < T(0.5) ? start + weight * (end - start) : end - (end - start) * (T(1) - weight);
}

struct Groups {
  std::vector<int64_t> a, z;
  explicit Groups(const torch::Tensor& bounds) {
    auto acc = bounds.accessor<int64_t, 2>();
    for (int64_t g = 0; g < bounds.size(0); ++g) {
      a.push_back(acc[g][0]);
      z.push_back(acc[g][1]);
    }
  }
};

// Rows [begin, end) of a (rows, width) tensor whose rows may be strided but whose units are contiguous.
template <typename T>
struct Rows {
  T* base;
  int64_t stride;
  Rows(const torch::Tensor& t) : base(t.data_ptr<T>()), stride(t.stride(0)) {
    TORCH_CHECK(t.dim() == 2 && t.stride(1) == 1, "bptt_kernel: expected (rows, units) with contiguous units");
  }
  T* operator[](int64_t i) const { return base + i * stride; }
};

template <typename T>
void forward_impl(const torch::Tensor& wt, const torch::Tensor& b, const torch::Tensor& context0,
                  const torch::Tensor& targets, const torch::Tensor& inv_tau, const torch::Tensor& rates,
                  const Groups& groups, torch::Tensor& X, torch::Tensor& Y, torch::Tensor& LP,
                  torch::Tensor& cross_rows, int64_t grain) {
  const int64_t batch = targets.size(0), steps = targets.size(1), io = targets.size(2), n = wt.size(0);
  auto U = torch::empty({2, batch, n}, X.options());
  auto pre = torch::empty({batch, n}, X.options());
  U[0].narrow(1, 0, io).zero_();
  U[0].narrow(1, io, n - io).copy_(context0);
  X[0].narrow(1, 0, io).copy_(targets.select(1, 0));
  X[0].narrow(1, io, n - io).copy_(torch::sigmoid(context0));
  const T* k = inv_tau.data_ptr<T>();
  const T* r = rates.data_ptr<T>();
  const int64_t n_groups = static_cast<int64_t>(groups.a.size());
  for (int64_t t = 0; t < steps - 1; ++t) {
    torch::Tensor x_t = X[t];
    at::addmm_out(pre, b, x_t, wt);                     // W x(t) + b
    Rows<T> u_now(U[t % 2]), u_next(U[(t + 1) % 2]), p(pre), y(Y[t]), lp(LP[t]), tgt(targets.select(1, t + 1));
    const bool more = t + 1 < steps - 1;                // is y(t+1) fed back as part of x(t+1)?
    Rows<T> x_next(more ? X[t + 1] : X[t]);
    double* cross = cross_rows[t].data_ptr<double>();
    at::parallel_for(0, batch, grain, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        T* un = u_next[i];
        const T* uc = u_now[i];
        const T* pi = p[i];
        for (int64_t j = 0; j < n; ++j) un[j] = lerp(uc[j], pi[j], k[j]);
        T* yi = y[i];
        T* lpi = lp[i];
        const T* ti = tgt[i];
        double cr = 0;
        for (int64_t g = 0; g < n_groups; ++g) {
          const int64_t a = groups.a[g], z = groups.z[g];
          T m = un[a];
#pragma omp simd reduction(max : m)
          for (int64_t j = a + 1; j < z; ++j) m = un[j] > m ? un[j] : m;
          T s = 0;
#pragma omp simd reduction(+ : s)
          for (int64_t j = a; j < z; ++j) {
            const T e = fast_exp(un[j] - m);
            yi[j] = e;
            s += e;
          }
          const T inv = T(1) / s, log_s = std::log(s);
          T c = 0;
#pragma omp simd reduction(+ : c)
          for (int64_t j = a; j < z; ++j) {
            yi[j] *= inv;
            lpi[j] = (un[j] - m) - log_s;
            c += ti[j] * lpi[j];
          }
          cr += c;
        }
        cross[i] = cr;
        if (more) {
          T* xi = x_next[i];
          for (int64_t j = 0; j < io; ++j) xi[j] = lerp(yi[j], ti[j], r[j]);   // (1 - r) y + r y*
          for (int64_t j = io; j < n; ++j) xi[j] = T(1) / (T(1) + fast_exp(-un[j]));
        }
      }
    });
  }
}

template <typename T>
void backward_impl(const torch::Tensor& wk, const torch::Tensor& keep_t, const torch::Tensor& targets,
                   const torch::Tensor& X, const torch::Tensor& Y, const Groups& groups, double c_,
                   torch::Tensor& G, int64_t grain) {
  const int64_t steps = Y.size(0) + 1, batch = Y.size(1), io = Y.size(2), n = wk.size(0);
  const T c = static_cast<T>(c_);
  const T* keep = keep_t.data_ptr<T>();
  const int64_t n_groups = static_cast<int64_t>(groups.a.size());
  auto dx = torch::empty({batch, n}, G.options());   // written by the matmul before each use
  // G[s] = g(s + 1) = dL/du(s + 1). Row i of G[s]: the loss gradient at y(s + 1), plus (when s + 1 < T - 1)
  // the leak of g(s + 2) and the derivatives of y(s + 1) and x_ctx(s + 1) applied to dx = g(s + 2) wk.
  for (int64_t s = steps - 2; s >= 0; --s) {
    const bool last = s == steps - 2;
    if (!last) at::mm_out(dx, G[s + 1], wk);
    Rows<T> g(G[s]), y(Y[s]), tgt(targets.select(1, s + 1)), x(X[s + 1 < steps - 1 ? s + 1 : s]);
    Rows<T> g_next(G[last ? s : s + 1]), d(dx);
    at::parallel_for(0, batch, grain, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        T* gi = g[i];
        const T* yi = y[i];
        const T* ti = tgt[i];
        const T* gn = g_next[i];
        const T* di = d[i];
        for (int64_t q = 0; q < n_groups; ++q) {
          const int64_t a = groups.a[q], z = groups.z[q];
          T tsum = 0, dot = 0;
#pragma omp simd reduction(+ : tsum, dot)
          for (int64_t j = a; j < z; ++j) {
            tsum += ti[j];
            dot += yi[j] * di[j];
          }
          if (last) {
            for (int64_t j = a; j < z; ++j) gi[j] = c * (yi[j] * tsum - ti[j]);
          } else {
            for (int64_t j = a; j < z; ++j) gi[j] = c * (yi[j] * tsum - ti[j]) + keep[j] * gn[j] + yi[j] * (di[j] - dot);
          }
        }
        if (last) {
          for (int64_t j = io; j < n; ++j) gi[j] = 0;
        } else {
          const T* xi = x[i];
          for (int64_t j = io; j < n; ++j) gi[j] = keep[j] * gn[j] + di[j] * xi[j] * (T(1) - xi[j]);
        }
      }
    });
  }
}

void check(const torch::Tensor& t, const char* name) {
  TORCH_CHECK(t.device().is_cpu(), "bptt_kernel: ", name, " must be on the CPU");
}

}  // namespace

// X (T-1, batch, n), Y and LP (T-1, batch, io) are filled; returns the cross-entropy's sum per step and row,
// sum_units y* log y, in float64.
torch::Tensor forward(torch::Tensor wt, torch::Tensor b, torch::Tensor context0, torch::Tensor targets,
                      torch::Tensor inv_tau, torch::Tensor rates, torch::Tensor group_bounds, torch::Tensor X,
                      torch::Tensor Y, torch::Tensor LP, int64_t grain) {
  for (auto* t : {&wt, &b, &context0, &targets, &X, &Y, &LP}) check(*t, "every tensor");
  TORCH_CHECK(targets.stride(2) == 1, "bptt_kernel: targets need contiguous units");
  TORCH_CHECK(inv_tau.numel() == wt.size(0) && rates.numel() == targets.size(2) &&
                  context0.size(1) == wt.size(0) - targets.size(2),
              "bptt_kernel: expected one 1/tau per unit, one feedback rate per IO unit and a context state per row");
  TORCH_CHECK(X.is_contiguous() && Y.is_contiguous() && LP.is_contiguous(), "bptt_kernel: X, Y, LP must be contiguous");
  const Groups groups(group_bounds);
  auto cross_rows = torch::empty({targets.size(1) - 1, targets.size(0)}, targets.options().dtype(torch::kFloat64));
  inv_tau = inv_tau.contiguous();
  rates = rates.contiguous();
  AT_DISPATCH_FLOATING_TYPES(targets.scalar_type(), "bptt_forward", [&] {
    forward_impl<scalar_t>(wt, b, context0, targets, inv_tau, rates, groups, X, Y, LP, cross_rows, grain);
  });
  return cross_rows;
}

// Fills G (T-1, batch, n) with g(1..T-1), given dx = g wk (wk already scaled by 1/tau and 1 - r).
void backward(torch::Tensor wk, torch::Tensor keep, torch::Tensor targets, torch::Tensor X, torch::Tensor Y,
              torch::Tensor group_bounds, double c, torch::Tensor G, int64_t grain) {
  for (auto* t : {&wk, &keep, &targets, &X, &Y, &G}) check(*t, "every tensor");
  TORCH_CHECK(G.is_contiguous(), "bptt_kernel: G must be contiguous");
  TORCH_CHECK(keep.numel() == wk.size(0), "bptt_kernel: expected one leak factor per unit");
  const Groups groups(group_bounds);
  keep = keep.contiguous();
  AT_DISPATCH_FLOATING_TYPES(targets.scalar_type(), "bptt_backward", [&] {
    backward_impl<scalar_t>(wk, keep, targets, X, Y, groups, c, G, grain);
  });
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  // Tensors only, no Python objects: other Python threads run meanwhile.
  m.def("forward", &forward, "MTRNN training pass, forward (fused per step)",
        pybind11::call_guard<pybind11::gil_scoped_release>());
  m.def("backward", &backward, "MTRNN training pass, backward (fused per step)",
        pybind11::call_guard<pybind11::gil_scoped_release>());
}
