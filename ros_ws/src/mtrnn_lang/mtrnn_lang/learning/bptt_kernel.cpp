// The MTRNN training pass's per-step work, fused (see mtrnn.py, class BPTT, for the equations).
//
// Each step is one matmul (ATen, on every thread) and then one pass over the batch rows that does
// all of that step's element-wise work while the row is in cache: in forward the leaky integrator,
// the softmax of every SOM group, its log, the cross-entropy, the feedback-rate mix and the next
// context activities; in backward the loss gradient, the adjoint's leak and the softmax and sigmoid
// derivatives. Unfused, the same step is a dozen tensor ops, each a pass over memory from Python.
//
// The mixed-precision pass keeps every product's operands in bfloat16 (the weights, the inputs X and the
// adjoints G), and the predictions Y that backward reads again; everything else is float: see forward_impl
// and backward_impl.
//
// Built at first use by torch.utils.cpp_extension (mtrnn_lang/kernel.py); the Python pass in
// mtrnn.py computes the same and is what tests compare this against.
#include <torch/extension.h>
#include <ATen/Parallel.h>
#include <ATen/core/dispatch/Dispatcher.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>
#if defined(__SSE__)
#include <immintrin.h>
#endif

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

// Rows [begin, end) of a (rows, width) tensor whose rows may be strided but whose units are contiguous;
// with an index, row i is the tensor's row index[i] (a minibatch's sequences, read where they are stored).
template <typename T>
struct Rows {
  T* base;
  int64_t stride;
  const int64_t* index = nullptr;
  Rows(const torch::Tensor& t, const int64_t* rows = nullptr)
      : base(static_cast<T*>(t.data_ptr())), stride(t.stride(0)), index(rows) {
    TORCH_CHECK(t.dim() == 2 && t.stride(1) == 1, "bptt_kernel: expected (rows, units) with contiguous units");
  }
  Rows(T* at, int64_t row_stride, const int64_t* rows = nullptr) : base(at), stride(row_stride), index(rows) {}
  T* operator[](int64_t i) const { return base + (index ? index[i] : i) * stride; }
};

// A (steps, rows, units) tensor, or (rows, steps, units) given ``step_dim`` 1, whose units are contiguous:
// step t's rows by pointer arithmetic (a tensor's select per step and buffer costs a microsecond each, 15
// per step of a minibatch).
template <typename T>
struct Steps {
  T* base;
  int64_t step_stride, row_stride;
  Steps(const torch::Tensor& t, int64_t step_dim = 0)
      : base(static_cast<T*>(t.data_ptr())), step_stride(t.stride(step_dim)), row_stride(t.stride(1 - step_dim)) {
    TORCH_CHECK(t.dim() == 3 && t.stride(2) == 1, "bptt_kernel: expected (steps, rows, units) with contiguous units");
  }
  Rows<T> operator()(int64_t t, const int64_t* index = nullptr) const {
    return Rows<T>(base + t * step_stride, row_stride, index);
  }
};

// bfloat16 as its 16 bits: float -> bf16 rounds to nearest even (vcvtneps2bf16 where the CPU has it);
// bf16 -> float is exact.
using bf16_t = uint16_t;

inline float from_bf16(bf16_t v) {
  const uint32_t bits = static_cast<uint32_t>(v) << 16;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

inline bf16_t to_bf16(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  if ((bits & 0x7fffffffu) > 0x7f800000u) return static_cast<bf16_t>((bits >> 16) | 0x40);   // NaN stays NaN
  bits += 0x7fffu + ((bits >> 16) & 1u);
  return static_cast<bf16_t>(bits >> 16);
}

inline void to_bf16_row(const float* src, bf16_t* dst, int64_t n) {
  int64_t j = 0;
#if defined(__AVX512BF16__)
  for (; j + 16 <= n; j += 16) {
    const __m256bh v = _mm512_cvtneps_pbh(_mm512_loadu_ps(src + j));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + j), reinterpret_cast<const __m256i&>(v));
  }
#endif
  for (; j < n; ++j) dst[j] = to_bf16(src[j]);
}

// Denormal floats (below 1.2e-38: softmax tails, the SOM codes' far units) cost a microcode assist per
// operation, and a float32 matmul whose inputs hold them runs 100x slower. Within this scope the thread
// flushes them to zero, as inputs and as results (MXCSR's DAZ and FTZ); the previous mode comes back after.
struct FlushDenormals {
#if defined(__SSE__)
  unsigned int saved;
  FlushDenormals() : saved(_mm_getcsr()) { _mm_setcsr(saved | 0x8040u); }
  ~FlushDenormals() { _mm_setcsr(saved); }
#endif
};

// x @ B for a bf16 B that every step of a minibatch multiplies by: B is reordered once into oneDNN's
// blocked layout for inputs of ``rows`` rows (mkldnn::_reorder_linear_weight, as PyTorch's frozen bf16
// linear layers do), which makes each 48-row product about 1.5x faster than at::mm, which reorders it
// on every call. Where PyTorch has not these ops, at::mm.
struct PackedProduct {
  torch::Tensor packed, plain;
  const c10::OperatorHandle* linear = nullptr;
  PackedProduct(const torch::Tensor& b, int64_t rows) : plain(b) {
    static const auto reorder = c10::Dispatcher::singleton().findSchema({"mkldnn::_reorder_linear_weight", ""});
    static const auto lin = c10::Dispatcher::singleton().findSchema({"mkldnn::_linear_pointwise", ""});
    if (!reorder || !lin || b.scalar_type() != torch::kBFloat16) return;
    try {
      torch::jit::Stack stack{b.t().contiguous(), c10::IValue(rows)};   // the weight as (out, in)
      reorder->callBoxed(&stack);
      packed = stack[0].toTensor();
      linear = &*lin;
    } catch (const c10::Error&) {   // this oneDNN cannot reorder for bf16 here: at::mm
      linear = nullptr;
    }
  }
  // x @ B into out (rows, cols) when not packed; packed, a new tensor
  torch::Tensor operator()(const torch::Tensor& x, torch::Tensor& out) const {
    if (!linear) return at::mm_out(out, x, plain);
    torch::jit::Stack stack{x, packed, c10::IValue(), c10::IValue(std::string("none")),
                            c10::IValue(c10::List<std::optional<at::Scalar>>()), c10::IValue()};
    linear->callBoxed(&stack);
    return stack[0].toTensor();
  }
};

// The next row's data on its way to this core's cache while the current row is computed. The targets and
// the stored X and Y of a step are read once per step, from rows that are far apart in memory (the
// minibatch's sequences), and most of both passes' element-wise time was the wait for those loads.
template <typename T>
inline void prefetch_row(const T* row, int64_t units) {
#if defined(__SSE__)
  const char* p = reinterpret_cast<const char*>(row);
  const int64_t bytes = units * static_cast<int64_t>(sizeof(T));
  for (int64_t offset = 0; offset < bytes; offset += 64) _mm_prefetch(p + offset, _MM_HINT_T0);
#endif
}

// A stored value as the compute type T: S is T (float32, float64 passes) or bf16_t (the mixed pass).
template <typename T, typename S>
inline T load(S v) {
  if constexpr (std::is_same_v<S, bf16_t>) return from_bf16(v); else return static_cast<T>(v);
}
template <typename S, typename T>
inline S from_float(T v) {
  if constexpr (std::is_same_v<S, bf16_t>) return to_bf16(v); else return static_cast<S>(v);
}

// The forward steps. S is the type of the matmuls' operands and results: the inputs X and the weights wt.
// With S = T everything is T; with S = bf16_t (T = float) the products run in bfloat16 (oneDNN, on AMX where
// the CPU has it) and all else in float: the bias, potentials, softmaxes, logs, the loss and the feedback mix.
template <typename T, typename S>
void forward_impl(const torch::Tensor& wt, const torch::Tensor& b, const torch::Tensor& context0,
                  const torch::Tensor& targets, const torch::Tensor& inputs, const int64_t* index,
                  const torch::Tensor& inv_tau,
                  const torch::Tensor& rates, const Groups& groups, torch::Tensor& X, torch::Tensor& Y,
                  torch::Tensor& LP, torch::Tensor& cross_rows, int64_t grain) {
  constexpr bool mixed = !std::is_same_v<S, T>;
  const int64_t batch = Y.size(1), steps = targets.size(1), io = targets.size(2), n = wt.size(0);
  auto U = torch::empty({2, batch, n}, targets.options());
  auto pre = torch::empty({batch, n}, X.options());
  U[0].narrow(1, 0, io).zero_();
  U[0].narrow(1, io, n - io).copy_(context0);
  {
    FlushDenormals flush;
    Rows<T> first = Steps<T>(inputs, 1)(0, index);
    Rows<S> x0 = Steps<S>(X)(0);
    for (int64_t i = 0; i < batch; ++i)
      for (int64_t j = 0; j < io; ++j) {
        const T v = first[i][j];                        // a copy does not flush: the first step is flushed here
        x0[i][j] = from_float<S>(std::abs(v) < std::numeric_limits<T>::min() ? T(0) : v);
      }
  }
  X[0].narrow(1, io, n - io).copy_(torch::sigmoid(context0));
  const T* k = inv_tau.data_ptr<T>();
  const T* r = rates.data_ptr<T>();
  const T* bias = b.data_ptr<T>();
  const int64_t n_groups = static_cast<int64_t>(groups.a.size());
  std::optional<PackedProduct> product;
  if constexpr (mixed) product.emplace(wt, batch);
  const bool keep_lp = LP.numel() > 0;                  // log y is written only for a caller that wants it
  const Steps<T> u_at(U), tgt_at(targets, 1), in_at(inputs, 1), lp_at(keep_lp ? LP : U);
  const Steps<S> x_at(X), y_at(Y);
  const bool own_inputs = inputs.data_ptr() != targets.data_ptr();   // inputs other than the targets (noise)
  const std::vector<torch::Tensor> x_steps = X.unbind(0);
  for (int64_t t = 0; t < steps - 1; ++t) {
    torch::Tensor w_x = pre;
    if constexpr (mixed) w_x = (*product)(x_steps[t], pre);   // W x(t), the bias added in float below
    else at::addmm_out(pre, b, x_steps[t], wt);                // W x(t) + b
    const Rows<T> u_now = u_at(t % 2), u_next = u_at((t + 1) % 2), tgt = tgt_at(t + 1, index),
                  in = in_at(t + 1, index);
    const Rows<S> p(static_cast<S*>(w_x.data_ptr()), w_x.stride(0)), y = y_at(t);
    const Rows<T> lp = lp_at(keep_lp ? t : 0);
    const bool more = t + 1 < steps - 1;                // is y(t+1) fed back as part of x(t+1)?
    const Rows<S> x_next = x_at(more ? t + 1 : t);
    double* cross = cross_rows.data_ptr<double>() + t * cross_rows.stride(0);
    at::parallel_for(0, batch, grain, [&](int64_t begin, int64_t end) {
      FlushDenormals flush;
      std::vector<T> scratch(mixed ? n : 0);            // x(t+1) in float, before it is rounded to bf16
      std::vector<T> y_row(mixed ? io : 0), lp_row(keep_lp ? 0 : io);   // y(t+1) in float; log y, unkept
      const auto prefetch = [&](int64_t row) {
        prefetch_row(tgt[row], io);
        if (own_inputs && more) prefetch_row(in[row], io);
        prefetch_row(y[row], io);                       // lines this row writes
        if (more) prefetch_row(x_next[row], n);
      };
      prefetch(begin);
      for (int64_t i = begin; i < end; ++i) {
        if (i + 1 < end) prefetch(i + 1);
        T* un = u_next[i];
        const T* uc = u_now[i];
        const S* pi = p[i];
        if constexpr (mixed) {
          for (int64_t j = 0; j < n; ++j) un[j] = lerp(uc[j], load<T>(pi[j]) + bias[j], k[j]);
        } else {
          for (int64_t j = 0; j < n; ++j) un[j] = lerp(uc[j], load<T>(pi[j]), k[j]);
        }
        T* yi;
        if constexpr (mixed) yi = y_row.data(); else yi = y[i];
        T* lpi = keep_lp ? lp[i] : lp_row.data();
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
          T* xi;
          if constexpr (mixed) xi = scratch.data(); else xi = x_next[i];
          const T* ini = in[i];                         // y*, or the noisy inputs that stand for it
          for (int64_t j = 0; j < io; ++j) xi[j] = lerp(yi[j], ini[j], r[j]);   // (1 - r) y + r y*
          for (int64_t j = io; j < n; ++j) xi[j] = T(1) / (T(1) + fast_exp(-un[j]));
          if constexpr (mixed) to_bf16_row(xi, x_next[i], n);
        }
        if constexpr (mixed) to_bf16_row(yi, y[i], io);
      }
    });
  }
}

// The backward steps. With S = T, G holds g(1..T-1) in T. With S = bf16_t, the adjoint runs in float (two
// steps of it in a scratch buffer) and G holds its bf16 copy, the operand of the products; then the float
// g(1) goes to g1 and the float sum over steps of g, row by row, to gsum (the bias gradient).
template <typename T, typename S>
void backward_impl(const torch::Tensor& wk, const torch::Tensor& keep_t, const torch::Tensor& targets,
                   const int64_t* index, const torch::Tensor& X, const torch::Tensor& Y, const Groups& groups, double c_,
                   torch::Tensor& G, torch::Tensor& g1, torch::Tensor& gsum, int64_t grain) {
  constexpr bool mixed = !std::is_same_v<S, T>;
  const int64_t steps = Y.size(0) + 1, batch = Y.size(1), io = Y.size(2), n = wk.size(0);
  const T c = static_cast<T>(c_);
  const T* keep = keep_t.data_ptr<T>();
  const int64_t n_groups = static_cast<int64_t>(groups.a.size());
  auto dx = torch::empty({batch, n}, G.options());   // written by the matmul before each use
  torch::Tensor ping = mixed ? torch::empty({2, batch, n}, targets.options()) : torch::Tensor();
  if constexpr (mixed) gsum.zero_();
  std::optional<PackedProduct> product;
  if constexpr (mixed) product.emplace(wk, batch);
  const Steps<T> tgt_at(targets, 1), g_at(mixed ? ping : G);
  const Steps<S> y_at(Y), x_at(X), stored_at(G);
  const std::vector<torch::Tensor> g_steps = G.unbind(0);
  // G[s] = g(s + 1) = dL/du(s + 1). Row i of G[s]: the loss gradient at y(s + 1), plus (when s + 1 < T - 1)
  // the leak of g(s + 2) and the derivatives of y(s + 1) and x_ctx(s + 1) applied to dx = g(s + 2) wk.
  for (int64_t s = steps - 2; s >= 0; --s) {
    const bool last = s == steps - 2;
    torch::Tensor g_w = dx;
    if (!last) {
      if constexpr (mixed) g_w = (*product)(g_steps[s + 1], dx);
      else at::mm_out(dx, g_steps[s + 1], wk);
    }
    const Rows<T> tgt = tgt_at(s + 1, index);
    const Rows<S> y = y_at(s), x = x_at(s + 1 < steps - 1 ? s + 1 : s), stored = stored_at(s);
    const Rows<S> d(static_cast<S*>(g_w.data_ptr()), g_w.stride(0));
    const Rows<T> g = mixed ? g_at(s % 2) : g_at(s), g_next = mixed ? g_at((s + 1) % 2) : g_at(last ? s : s + 1);
    T* acc = mixed ? gsum.data_ptr<T>() : nullptr;
    const int64_t acc_stride = mixed ? gsum.stride(0) : 0;
    at::parallel_for(0, batch, grain, [&](int64_t begin, int64_t end) {
      FlushDenormals flush;
      const auto prefetch = [&](int64_t row) {
        prefetch_row(tgt[row], io);
        prefetch_row(y[row], io);
        if (!last) prefetch_row(x[row] + io, n - io);
      };
      prefetch(begin);
      for (int64_t i = begin; i < end; ++i) {
        if (i + 1 < end) prefetch(i + 1);
        T* gi = g[i];
        const S* yi = y[i];
        const T* ti = tgt[i];
        const T* gn = g_next[i];
        const S* di = d[i];
        for (int64_t q = 0; q < n_groups; ++q) {
          const int64_t a = groups.a[q], z = groups.z[q];
          T tsum = 0, dot = 0;
          if (last) {                                   // no dx at the last step
#pragma omp simd reduction(+ : tsum)
            for (int64_t j = a; j < z; ++j) tsum += ti[j];
          } else {
#pragma omp simd reduction(+ : tsum, dot)
            for (int64_t j = a; j < z; ++j) {
              tsum += ti[j];
              dot += load<T>(yi[j]) * load<T>(di[j]);
            }
          }
          if (last) {
            for (int64_t j = a; j < z; ++j) gi[j] = c * (load<T>(yi[j]) * tsum - ti[j]);
          } else {
            for (int64_t j = a; j < z; ++j)
              gi[j] = c * (load<T>(yi[j]) * tsum - ti[j]) + keep[j] * gn[j] + load<T>(yi[j]) * (load<T>(di[j]) - dot);
          }
        }
        if (last) {
          for (int64_t j = io; j < n; ++j) gi[j] = 0;
        } else {
          const S* xi = x[i];
          for (int64_t j = io; j < n; ++j) {
            const T xj = load<T>(xi[j]);
            gi[j] = keep[j] * gn[j] + load<T>(di[j]) * xj * (T(1) - xj);
          }
        }
        if constexpr (mixed) {
          T* ai = acc + i * acc_stride;
#pragma omp simd
          for (int64_t j = 0; j < n; ++j) ai[j] += gi[j];
          to_bf16_row(gi, stored[i], n);
        }
      }
    });
  }
  if constexpr (mixed) g1.copy_(ping[0]);
}

void check(const torch::Tensor& t, const char* name) {
  TORCH_CHECK(t.device().is_cpu(), "bptt_kernel: ", name, " must be on the CPU");
}

}  // namespace

// Which rows of targets (sequences, steps, io) form the minibatch: ``index`` (int64, one per row), or all of
// them in order (an empty index).
static const int64_t* rows_of(const torch::Tensor& targets, const torch::Tensor& index, int64_t batch) {
  if (index.numel() == 0) {
    TORCH_CHECK(targets.size(0) == batch, "bptt_kernel: expected ", batch, " target sequences");
    return nullptr;
  }
  TORCH_CHECK(index.scalar_type() == torch::kInt64 && index.is_contiguous() && index.numel() == batch,
              "bptt_kernel: expected one int64 sequence index per row");
  const int64_t* rows = index.data_ptr<int64_t>();
  for (int64_t i = 0; i < batch; ++i)
    TORCH_CHECK(rows[i] >= 0 && rows[i] < targets.size(0), "bptt_kernel: sequence index out of range");
  return rows;
}

// X (T-1, batch, n), Y and LP (T-1, batch, io) are filled (LP only if not empty; Y and X in bf16 for the mixed pass); returns the cross-entropy's sum per step and row,
// sum_units y* log y, in float64. The minibatch is the sequences ``index`` of targets (all, if empty).
// ``inputs`` (the targets' shape and strides) stands for the targets where they are the network's input: x(0)
// and the feedback mix; the loss is against the targets. Pass the targets themselves for the plain pass.
torch::Tensor forward(torch::Tensor wt, torch::Tensor b, torch::Tensor context0, torch::Tensor targets,
                      torch::Tensor inputs, torch::Tensor index, torch::Tensor inv_tau, torch::Tensor rates, torch::Tensor group_bounds,
                      torch::Tensor X, torch::Tensor Y, torch::Tensor LP, int64_t grain) {
  for (auto* t : {&wt, &b, &context0, &targets, &inputs, &index, &X, &Y, &LP}) check(*t, "every tensor");
  TORCH_CHECK(targets.stride(2) == 1, "bptt_kernel: targets need contiguous units");
  TORCH_CHECK(inputs.sizes() == targets.sizes() && inputs.strides() == targets.strides() &&
                  inputs.scalar_type() == targets.scalar_type(),
              "bptt_kernel: inputs need the targets' shape, strides and dtype");
  TORCH_CHECK(targets.dim() == 3 && targets.size(1) >= 2, "bptt_kernel: sequences need at least two steps");
  TORCH_CHECK(inv_tau.numel() == wt.size(0) && rates.numel() == targets.size(2) &&
                  context0.size(1) == wt.size(0) - targets.size(2),
              "bptt_kernel: expected one 1/tau per unit, one feedback rate per IO unit and a context state per row");
  TORCH_CHECK(X.is_contiguous() && Y.is_contiguous() && LP.is_contiguous(), "bptt_kernel: X, Y, LP must be contiguous");
  TORCH_CHECK(LP.numel() == 0 || LP.sizes() == Y.sizes(), "bptt_kernel: LP is (T-1, batch, io), or empty (not kept)");
  const Groups groups(group_bounds);
  const int64_t* rows = rows_of(targets, index, Y.size(1));
  auto cross_rows = torch::empty({targets.size(1) - 1, Y.size(1)}, targets.options().dtype(torch::kFloat64));
  inv_tau = inv_tau.contiguous();
  rates = rates.contiguous();
  if (X.scalar_type() == torch::kBFloat16) {             // the mixed pass: bf16 products, float elsewhere
    TORCH_CHECK(targets.scalar_type() == torch::kFloat32 && wt.scalar_type() == torch::kBFloat16 &&
                    Y.scalar_type() == torch::kBFloat16,
                "bptt_kernel: the bf16 pass takes float32 targets, bf16 weights, X and Y");
    forward_impl<float, bf16_t>(wt, b, context0, targets, inputs, rows, inv_tau, rates, groups, X, Y, LP, cross_rows, grain);
    return cross_rows;
  }
  AT_DISPATCH_FLOATING_TYPES(targets.scalar_type(), "bptt_forward", [&] {
    forward_impl<scalar_t, scalar_t>(wt, b, context0, targets, inputs, rows, inv_tau, rates, groups, X, Y, LP, cross_rows, grain);
  });
  return cross_rows;
}

// Fills G (T-1, batch, n) with g(1..T-1), given dx = g wk (wk already scaled by 1/tau and 1 - r). The bf16
// pass (bf16 G, X and wk) also fills g1 (batch, n) with g(1) and gsum (batch, n) with sum_t g(t), in float;
// the float32 and float64 passes leave both alone (pass empty tensors).
void backward(torch::Tensor wk, torch::Tensor keep, torch::Tensor targets, torch::Tensor index, torch::Tensor X,
              torch::Tensor Y, torch::Tensor group_bounds, double c, torch::Tensor G, torch::Tensor g1,
              torch::Tensor gsum, int64_t grain) {
  for (auto* t : {&wk, &keep, &targets, &index, &X, &Y, &G, &g1, &gsum}) check(*t, "every tensor");
  TORCH_CHECK(G.is_contiguous(), "bptt_kernel: G must be contiguous");
  TORCH_CHECK(keep.numel() == wk.size(0), "bptt_kernel: expected one leak factor per unit");
  const Groups groups(group_bounds);
  const int64_t* rows = rows_of(targets, index, Y.size(1));
  keep = keep.contiguous();
  if (G.scalar_type() == torch::kBFloat16) {
    TORCH_CHECK(targets.scalar_type() == torch::kFloat32 && wk.scalar_type() == torch::kBFloat16 &&
                    X.scalar_type() == torch::kBFloat16 && Y.scalar_type() == torch::kBFloat16 && g1.scalar_type() == torch::kFloat32 &&
                    gsum.scalar_type() == torch::kFloat32 && g1.sizes() == gsum.sizes() && gsum.stride(1) == 1 &&
                    g1.size(0) == G.size(1) && g1.size(1) == G.size(2),
                "bptt_kernel: the bf16 backward takes bf16 G, X and wk, and float32 (batch, n) g1 and gsum");
    backward_impl<float, bf16_t>(wk, keep, targets, rows, X, Y, groups, c, G, g1, gsum, grain);
    return;
  }
  AT_DISPATCH_FLOATING_TYPES(targets.scalar_type(), "bptt_backward", [&] {
    backward_impl<scalar_t, scalar_t>(wk, keep, targets, rows, X, Y, groups, c, G, g1, gsum, grain);
  });
}

static void check_square(const torch::Tensor& t, int64_t n, const char* name) {
  TORCH_CHECK(t.device().is_cpu() && t.dim() == 2 && t.size(0) == n && t.size(1) == n, "bptt_kernel: ", name,
              " must be a (n, n) CPU tensor");
}

// The mixed pass's two weight operands in one pass over the float32 (n, n) W: the masked weights
// wm = W * mask, and the adjoint's wk = wm * outer(inv_tau, scale), both rounded to bf16, in the layouts their
// products take as oneDNN weights ((out, in), see PackedProduct): wm as W is, and wk transposed (wk_t[j][i] =
// wk[i][j]: dx = g wk). Tensor ops take five passes and a transposing copy for the same.
std::vector<torch::Tensor> weights_bf16(torch::Tensor W, torch::Tensor mask, torch::Tensor inv_tau, torch::Tensor scale) {
  const int64_t n = W.size(0);
  check_square(W, n, "W");
  check_square(mask, n, "mask");
  TORCH_CHECK(inv_tau.numel() == n && scale.numel() == n && W.scalar_type() == torch::kFloat32 &&
                  mask.scalar_type() == torch::kFloat32 && inv_tau.scalar_type() == torch::kFloat32 &&
                  scale.scalar_type() == torch::kFloat32,
              "bptt_kernel: weights_bf16 takes float32 W and mask, and n float32 inv_tau and scale");
  W = W.contiguous();
  mask = mask.contiguous();
  inv_tau = inv_tau.contiguous();
  scale = scale.contiguous();
  auto wm = torch::empty({n, n}, W.options().dtype(torch::kBFloat16));
  auto wk_t = torch::empty_like(wm);
  const float *w = W.data_ptr<float>(), *m = mask.data_ptr<float>(), *k = inv_tau.data_ptr<float>(),
              *sc = scale.data_ptr<float>();
  auto* out_m = static_cast<bf16_t*>(wm.data_ptr());
  auto* out_k = static_cast<bf16_t*>(wk_t.data_ptr());
  constexpr int64_t block = 32;                       // rows of wm (and columns of wk_t) at a time
  at::parallel_for(0, (n + block - 1) / block, 1, [&](int64_t first, int64_t last) {
    std::vector<float> row(n), scaled(block * n), column(block);
    for (int64_t b = first; b < last; ++b) {
      const int64_t i0 = b * block, rows = std::min(block, n - i0);
      for (int64_t r = 0; r < rows; ++r) {
        const int64_t i = i0 + r;
        const float *wi = w + i * n, *mi = m + i * n;
        float* si = scaled.data() + r * n;
#pragma omp simd
        for (int64_t j = 0; j < n; ++j) {
          row[j] = wi[j] * mi[j];
          si[j] = row[j] * (k[i] * sc[j]);
        }
        to_bf16_row(row.data(), out_m + i * n, n);
      }
      for (int64_t j = 0; j < n; ++j) {               // column j of this block of wk is row j of wk_t
        for (int64_t r = 0; r < rows; ++r) column[r] = scaled[r * n + j];
        to_bf16_row(column.data(), out_k + j * n + i0, rows);
      }
    }
  });
  return {wm, wk_t};
}

// The weight gradient's last step, in one pass: product (bf16, (n, n)) * mask * inv_tau[row], in float32.
torch::Tensor masked_gradient(torch::Tensor product, torch::Tensor mask, torch::Tensor inv_tau) {
  const int64_t n = product.size(0);
  check_square(product, n, "the product");
  check_square(mask, n, "mask");
  TORCH_CHECK(product.scalar_type() == torch::kBFloat16 && mask.scalar_type() == torch::kFloat32 &&
                  inv_tau.scalar_type() == torch::kFloat32 && inv_tau.numel() == n,
              "bptt_kernel: masked_gradient takes a bf16 product, a float32 mask and n float32 inv_tau");
  product = product.contiguous();
  mask = mask.contiguous();
  inv_tau = inv_tau.contiguous();
  auto out = torch::empty({n, n}, mask.options());
  const auto* p = static_cast<const bf16_t*>(product.data_ptr());
  const float *m = mask.data_ptr<float>(), *k = inv_tau.data_ptr<float>();
  float* o = out.data_ptr<float>();
  at::parallel_for(0, n, 16, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const bf16_t* pi = p + i * n;
      const float* mi = m + i * n;
      float* oi = o + i * n;
#pragma omp simd
      for (int64_t j = 0; j < n; ++j) oi[j] = from_bf16(pi[j]) * (mi[j] * k[i]);
    }
  });
  return out;
}

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  m.def("weights_bf16", &weights_bf16, "the bf16 pass's masked weights and transposed adjoint weights, in one pass",
        pybind11::call_guard<pybind11::gil_scoped_release>());
  m.def("masked_gradient", &masked_gradient, "the bf16 pass's weight gradient, masked and scaled, in float32",
        pybind11::call_guard<pybind11::gil_scoped_release>());
  // Tensors only, no Python objects: other Python threads run meanwhile.
  m.def("forward", &forward, "MTRNN training pass, forward (fused per step)",
        pybind11::call_guard<pybind11::gil_scoped_release>());
  m.def("backward", &backward, "MTRNN training pass, backward (fused per step)",
        pybind11::call_guard<pybind11::gil_scoped_release>());
}
