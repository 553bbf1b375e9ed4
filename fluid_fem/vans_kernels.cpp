#include "fluid_fem/vans_kernels.h"

#include <Eigen/Dense>
#include <cmath>
#include <unsupported/Eigen/AutoDiff>

#include "fluid_fem/quadrature.h"

namespace sortflow::fluid {

namespace {

template <int D>
struct CellRule {
  static const std::vector<QuadraturePoint>& get() {
    static const std::vector<QuadraturePoint> q = simplex_rule(D, 2);
    return q;
  }
};

template <int D>
Eigen::Matrix<double, D, 1> head(const Vec3& v) {
  return v.template head<D>();
}

}  // namespace

const std::vector<std::array<double, 3>>& facet_points(int D) {
  static const auto make = [](int d) {
    std::vector<std::array<double, 3>> pts;
    for (const auto& q : simplex_rule(d - 1, 2)) pts.push_back({q.bary[0], q.bary[1], q.bary[2]});
    return pts;
  };
  static const std::vector<std::array<double, 3>> p2 = make(2), p3 = make(3);
  return D == 2 ? p2 : p3;
}

const std::vector<double>& facet_weights(int D) {
  static const auto make = [](int d) {
    std::vector<double> w;
    for (const auto& q : simplex_rule(d - 1, 2)) w.push_back(q.weight);
    return w;
  };
  static const std::vector<double> w2 = make(2), w3 = make(3);
  return D == 2 ? w2 : w3;
}

namespace {

/// The P1 fields at facet quadrature point qi of facet f of cell c: the weight
/// w = w_q |F|, the shape functions N_a there (0 at the node off the facet), φ, 1/φ and u.
template <int D>
struct FacetPoint {
  FacetPoint(const CellData<D>& c, const FacetData<D>& f, std::size_t qi)
      : w(f.axisymmetric ? facet_weights(D)[qi] * f.measure * f.radius[qi]
                         : facet_weights(D)[qi] * f.measure),
        N(shape_values(f, qi)),
        phi(N.dot(c.phi)),
        iphi(1.0 / phi),
        u(c.u * N) {}
  static Eigen::Matrix<double, D + 1, 1> shape_values(const FacetData<D>& f, std::size_t qi) {
    Eigen::Matrix<double, D + 1, 1> N = Eigen::Matrix<double, D + 1, 1>::Zero();
    for (int j = 0; j < D; ++j) N[f.local[j]] = facet_points(D)[qi][j];
    return N;
  }
  double w;
  Eigen::Matrix<double, D + 1, 1> N;
  double phi, iphi;
  Eigen::Matrix<double, D, 1> u;
};

}  // namespace

// -------------------------------------------------------------------------------------
// Cell kernel
// -------------------------------------------------------------------------------------
template <int D>
void cell_kernel(const CellData<D>& c, const KernelParams& k, ElemSystem<D>& out, bool jacobian) {
  constexpr int NB = D + 1, NU = D * NB;
  using VecD = Eigen::Matrix<double, D, 1>;
  using MatD = Eigen::Matrix<double, D, D>;
  using VecB = Eigen::Matrix<double, NB, 1>;
  using VecU = Eigen::Matrix<double, NU, 1>;
  const double rho = k.rho, mu = k.mu, V = c.volume;
  const VecD g = head<D>(k.gravity);
  // ru, rp, uu, up, pu are assigned below; only pp accumulates from zero
  if (jacobian) out.pp.setZero();

  const MatD G = c.u * c.grad.transpose();  // G_ij = ∂_j u_i
  const double divu = G.trace();
  const VecD gphi = c.grad * c.phi;  // ∇φ
  const VecD gp = c.grad * c.p;      // ∇p

  // ---- Galerkin terms: quadrature sums ----
  Eigen::Matrix<double, D, NB> P = Eigen::Matrix<double, D, NB>::Zero();  // ∫ N_a (pointwise)
  MatD A = MatD::Zero();                                                  // ∫ u⊗u/φ
  VecD ubar = VecD::Zero();                                               // ∫ u/φ
  VecB cont = VecB::Zero();  // ∫ N_a (∂φ/∂t − s_m)
  Eigen::Matrix<double, NB, NB> M = Eigen::Matrix<double, NB, NB>::Zero();  // ∫ N_aN_b(ρα+γ/φ)
  VecB s = VecB::Zero(), m = VecB::Zero();                                // ∫ N_b/φ, ∫ φ N_a
  Eigen::Matrix<double, D, NB> v = Eigen::Matrix<double, D, NB>::Zero();  // ∫ N_b u/φ
  for (const auto& q : CellRule<D>::get()) {
    const double w = q.weight * V;
    VecB N;
    for (int a = 0; a < NB; ++a) N[a] = q.bary[a];
    const double phi = N.dot(c.phi), iphi = 1.0 / phi;
    const VecD u = c.u * N;
    const double gam = N.dot(c.gamma);
    VecD src = VecD::Zero();
    double msrc = 0.0;
    if (k.momentum_source || k.mass_source) {
      Vec3 x = Vec3::Zero();
      for (int a = 0; a < NB; ++a) x += N[a] * c.x[a];
      if (k.momentum_source) src = head<D>((*k.momentum_source)(x, k.time));
      if (k.mass_source) msrc = (*k.mass_source)(x, k.time);
    }
    const VecD pointwise = rho * (k.alpha * u - c.hist * N) + phi * gp + gam * iphi * u -
                           (phi * rho * g + c.f * N + src);
    P.noalias() += (w * pointwise) * N.transpose();
    A.noalias() += (w * iphi) * u * u.transpose();
    ubar += (w * iphi) * u;
    cont += (w * (N.dot(c.phidot) - msrc)) * N;
    if (!jacobian) continue;
    M.noalias() += (w * (rho * k.alpha + gam * iphi)) * N * N.transpose();
    s += (w * iphi) * N;
    m += (w * phi) * N;
    v.noalias() += (w * iphi) * u * N.transpose();
  }
  // 2μφD(u/φ) integrated: 2μ sym(|K| G − (∫u/φ) ∇φᵀ)
  const MatD Vs =
      mu * ((V * G - ubar * gphi.transpose()) + (V * G - ubar * gphi.transpose()).transpose());
  const VecD umean = c.u.rowwise().mean();
  {
    const Eigen::Matrix<double, D, NB> mom = P + (Vs - rho * A) * c.grad;
    for (int a = 0; a < NB; ++a) out.ru.template segment<D>(a * D) = mom.col(a);
    out.rp = cont - V * (c.grad.transpose() * umean);
  }
  if (jacobian) {
    // h_b = μ(|K|∇N_b − (∫N_b/φ) ∇φ) − ρ ∫N_b u/φ;  K_uu(a,i;b,k) = δ_ik (M_ab + h_b·∇N_a) + h_b,i
    // ∂_kN_a
    const Eigen::Matrix<double, D, NB> h = mu * (V * c.grad - gphi * s.transpose()) - rho * v;
    const Eigen::Matrix<double, NB, NB> hg = M + c.grad.transpose() * h;  // (a, b): M_ab + ∇N_a·h_b
    for (int a = 0; a < NB; ++a)
      for (int i = 0; i < D; ++i) {
        double* row = &out.uu(a * D + i, 0);
        for (int b = 0; b < NB; ++b)
          for (int kk = 0; kk < D; ++kk)
            row[b * D + kk] = h(i, b) * c.grad(kk, a) + (i == kk ? hg(a, b) : 0.0);
      }
    for (int a = 0; a < NB; ++a) {
      out.up.template block<D, NB>(a * D, 0).noalias() = m[a] * c.grad;
      for (int b = 0; b < NB; ++b)
        out.pu.template block<1, D>(a, b * D) = (-V / NB) * c.grad.col(a).transpose();
    }
  }

  // ---- stabilisation at the centroid ----
  const Stabilisation& st = k.stab;
  if (!(st.pspg || st.supg || st.lsic)) return;
  const double cb = 1.0 / NB;
  const double phi = c.phi.mean(), iphi = 1.0 / phi;
  const VecD uc = umean, bc = c.hist.rowwise().mean(), fc = c.f.rowwise().mean();
  const double gam = c.gamma.mean(), phidot = c.phidot.mean();
  const VecD uf = uc * iphi;
  const double speed = uf.norm(), hh = c.h, nu = mu / rho;
  VecD src = VecD::Zero();
  double msrc = 0.0;
  if (k.momentum_source || k.mass_source) {
    Vec3 x = Vec3::Zero();
    for (int a = 0; a < NB; ++a) x += cb * c.x[a];
    if (k.momentum_source) src = head<D>((*k.momentum_source)(x, k.time));
    if (k.mass_source) msrc = (*k.mass_source)(x, k.time);
  }
  const double ufgphi = uf.dot(gphi);
  const VecD r = rho * (k.alpha * uc - bc) + rho * (G * uf + uf * divu - uf * ufgphi) + phi * gp -
                 phi * rho * g - fc + gam * uf - src;
  double S = 4.0 * speed * speed / (hh * hh) + (4.0 * nu / (hh * hh)) * (4.0 * nu / (hh * hh));
  if (k.inv_dt > 0.0) S += 4.0 * k.inv_dt * k.inv_dt;
  if (st.drag_in_tau) S += (gam / (rho * phi)) * (gam / (rho * phi));
  const double tau = 1.0 / std::sqrt(S);
  const double re_h = speed * hh / (2.0 * nu);
  const double tau_c = re_h < 3.0 ? hh * hh * speed * speed / (12.0 * nu) : 0.5 * hh * speed;
  const double e = divu + phidot - msrc;
  const double t_supg = st.supg ? tau : 0.0, t_lsic = st.lsic ? tau_c : 0.0;
  const double t_pspg = st.pspg ? tau : 0.0;
  const VecB ufg = c.grad.transpose() * uf;  // u_f·∇N_a
  VecU Sr, Dv;                               // Sr(a,i) = ufg_a r_i, Dv(a,i) = ∂_iN_a
  for (int a = 0; a < NB; ++a) {
    Sr.template segment<D>(a * D) = ufg[a] * r;
    Dv.template segment<D>(a * D) = c.grad.col(a);
  }
  out.ru += V * (t_supg * Sr + (rho * t_lsic * e) * Dv);
  out.rp += (V * t_pspg / rho) * (c.grad.transpose() * r);
  if (!jacobian) return;
  // dr/du_{b,k} = Dr(:, bD+k), dr/dp_b = φ ∇N_b;  dτ/du_{b,k} = −4τ³/h² u_f,k c_b/φ
  const double dtau_coef = -4.0 * tau * tau * tau / (hh * hh) * cb * iphi;
  const double dtauc_coef = re_h < 3.0 ? hh * hh / (6.0 * nu) * cb * iphi
                                       : (speed > 0 ? 0.5 * hh * cb * iphi / speed : 0.0);
  // Dr (row-major D × NU), Uf(b·D+k) = u_f,k
  double Dr[D][NU], Uf[NU], Dva[NU];
  const MatD base = rho * cb * iphi * (G - uf * gphi.transpose());
  const double dd0 = cb * (rho * k.alpha + rho * iphi * divu - rho * iphi * ufgphi + gam * iphi);
  for (int b = 0; b < NB; ++b)
    for (int kk = 0; kk < D; ++kk) {
      const int j = b * D + kk;
      Uf[j] = uf[kk];
      Dva[j] = Dv[j];
      for (int i = 0; i < D; ++i)
        Dr[i][j] = base(i, kk) + rho * uf[i] * c.grad(kk, b) + (i == kk ? dd0 + rho * ufg[b] : 0.0);
    }
  // SUPG + LSIC, velocity block, one pass per row (a, i):
  //   V[(dτ Sr + ρ e dτ_c Dv)_ai Uf_j + ρ τ_c Dv_ai Dv_j + τ ufg_a Dr(i, j) + τ c_b/φ r_i ∂_kN_a]
  const double cl_s = st.supg ? V * dtau_coef : 0.0;
  const double cl_l = st.lsic ? V * rho * e * dtauc_coef : 0.0;
  const double cd = V * rho * t_lsic;
  for (int a = 0; a < NB; ++a)
    for (int i = 0; i < D; ++i) {
      const int row = a * D + i;
      const double s1 = cl_s * Sr[row] + cl_l * Dv[row], s2 = cd * Dv[row];
      const double s3 = V * t_supg * ufg[a];
      double w[D];
      for (int kk = 0; kk < D; ++kk) w[kk] = V * t_supg * cb * iphi * r[i] * c.grad(kk, a);
      double* out_row = &out.uu(row, 0);
      for (int b = 0; b < NB; ++b)
        for (int kk = 0; kk < D; ++kk) {
          const int j = b * D + kk;
          out_row[j] += s1 * Uf[j] + s2 * Dva[j] + s3 * Dr[i][j] + w[kk];
        }
      if (st.supg)
        for (int b = 0; b < NB; ++b) out.up(row, b) += s3 * phi * c.grad(i, b);
    }
  if (st.pspg) {
    const VecB gr = c.grad.transpose() * r;  // ∇N_a·r
    for (int a = 0; a < NB; ++a) {
      const double c1 = V / rho * dtau_coef * gr[a], c2 = V / rho * tau;
      double* out_row = &out.pu(a, 0);
      for (int j = 0; j < NU; ++j) {
        double sum = 0.0;
        for (int i = 0; i < D; ++i) sum += c.grad(i, a) * Dr[i][j];
        out_row[j] += c1 * Uf[j] + c2 * sum;
      }
      for (int b = 0; b < NB; ++b)
        out.pp(a, b) += V / rho * tau * phi * c.grad.col(a).dot(c.grad.col(b));
    }
  }
}

// -------------------------------------------------------------------------------------
// Cell kernel, uniform φ on the cell, γ = 0, no analytic sources (see the header)
// -------------------------------------------------------------------------------------
template <int D>
void cell_kernel_uniform(const CellGeometry<D>& geo, const UniformCellState<D>& c,
                         const KernelParams& k, ElemBlock<D>& out, bool jacobian) {
  constexpr int NB = D + 1, BS = D + 1;
  const double rho = k.rho, mu = k.mu, V = geo.volume, hh = geo.h, nu = mu / rho;
  const double phi = c.phi, iphi = 1.0 / phi, cb = 1.0 / NB;
  const double c0 = V / ((D + 1) * (D + 2));  // ∫N_aN_b = c0 (1 + δ_ab)
  const double* gr = geo.grad;                // ∇N_a = gr[a·D .. a·D + D)
  auto grad = [gr](int i, int a) { return gr[a * D + i]; };

  // nodal sums and centroid values
  double S[D] = {}, hsum[D] = {}, fsum[D] = {}, G[D][D] = {}, gp[D] = {}, phidot_sum = 0.0;
  for (int a = 0; a < NB; ++a) {
    for (int i = 0; i < D; ++i) {
      S[i] += c.u[a][i];
      hsum[i] += c.hist[a][i];
      fsum[i] += c.f[a][i];
      gp[i] += c.p[a] * grad(i, a);
      for (int j = 0; j < D; ++j) G[i][j] += c.u[a][i] * grad(j, a);  // ∂_j u_i
    }
    phidot_sum += c.phidot[a];
  }
  double divu = 0.0;
  for (int i = 0; i < D; ++i) divu += G[i][i];
  double uc[D], uf[D], speed2 = 0.0;
  for (int i = 0; i < D; ++i) {
    uc[i] = cb * S[i];
    uf[i] = uc[i] * iphi;
    speed2 += uf[i] * uf[i];
  }

  // ---- Galerkin residual ----
  // pointwise momentum integrand at node b (linear in x): ρ(αu − b) + φ∇p − φρg − f
  double pw[NB][D], pwsum[D] = {};
  for (int b = 0; b < NB; ++b)
    for (int i = 0; i < D; ++i) {
      pw[b][i] = rho * (k.alpha * c.u[b][i] - c.hist[b][i]) + phi * gp[i] -
                 phi * rho * k.gravity[i] - c.f[b][i];
      pwsum[i] += pw[b][i];
    }
  // F = 2μ|K| sym(G) − ρ ∫u⊗u/φ,  ∫u⊗u = c0 (S Sᵀ + Σ_b u_b u_bᵀ)
  double F[D][D];
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < D; ++j) {
      double uu = S[i] * S[j];
      for (int b = 0; b < NB; ++b) uu += c.u[b][i] * c.u[b][j];
      F[i][j] = mu * V * (G[i][j] + G[j][i]) - rho * c0 * iphi * uu;
    }
  for (int a = 0; a < NB; ++a) {
    for (int i = 0; i < D; ++i) {
      double v = c0 * (pwsum[i] + pw[a][i]);
      for (int j = 0; j < D; ++j) v += F[i][j] * grad(j, a);
      out.r[a * BS + i] = v;
    }
    double gu = 0.0;
    for (int i = 0; i < D; ++i) gu += grad(i, a) * uc[i];
    out.r[a * BS + D] = c0 * (phidot_sum + c.phidot[a]) - V * gu;
  }

  // ---- stabilisation residual at the centroid (as in cell_kernel, with ∇φ = 0, γ = 0) ----
  const Stabilisation& st = k.stab;
  const double speed = std::sqrt(speed2);
  double r[D];
  for (int i = 0; i < D; ++i) {
    double Gu = 0.0;
    for (int j = 0; j < D; ++j) Gu += G[i][j] * uf[j];
    r[i] = rho * (k.alpha * uc[i] - cb * hsum[i]) + rho * (Gu + uf[i] * divu) + phi * gp[i] -
           phi * rho * k.gravity[i] - cb * fsum[i];
  }
  double Ssum = 4.0 * speed2 / (hh * hh) + (4.0 * nu / (hh * hh)) * (4.0 * nu / (hh * hh));
  if (k.inv_dt > 0.0) Ssum += 4.0 * k.inv_dt * k.inv_dt;
  const double tau = 1.0 / std::sqrt(Ssum);
  const double re_h = speed * hh / (2.0 * nu);
  const double tau_c = re_h < 3.0 ? hh * hh * speed2 / (12.0 * nu) : 0.5 * hh * speed;
  const double e = divu + cb * phidot_sum;
  const double t_supg = st.supg ? tau : 0.0, t_lsic = st.lsic ? tau_c : 0.0;
  const double t_pspg = st.pspg ? tau : 0.0;
  double ufg[NB], gr_r[NB];  // u_f·∇N_a, ∇N_a·r
  for (int a = 0; a < NB; ++a) {
    ufg[a] = 0.0;
    gr_r[a] = 0.0;
    for (int i = 0; i < D; ++i) {
      ufg[a] += grad(i, a) * uf[i];
      gr_r[a] += grad(i, a) * r[i];
    }
  }
  for (int a = 0; a < NB; ++a) {
    for (int i = 0; i < D; ++i)
      out.r[a * BS + i] += V * (t_supg * ufg[a] * r[i] + rho * t_lsic * e * grad(i, a));
    out.r[a * BS + D] += (V * t_pspg / rho) * gr_r[a];
  }
  if (!jacobian) return;

  // ---- Jacobian: Galerkin + stabilisation in one pass ----
  // Galerkin: h_b = μ|K|∇N_b − ρ ∫N_b u/φ,  K(a,i; b,k) = δ_ik (M_ab + ∇N_a·h_b) + h_b,i ∂_kN_a,
  // K(a,i; b,p) = ∫φN_a ∂_iN_b, K(a,p; b,k) = −|K|/(D+1) ∂_kN_a.
  // Stabilisation (cell_kernel's terms, regrouped): dr_i/du_{b,k} = Dr_ik(b) with
  //   Dr_ik(b) = β G_ik + ρ u_f,i ∂_kN_b + δ_ik (d0 + ρ ufg_b),  β = ρ/((D+1)φ),
  // dτ/du_{b,k} = −4τ³/h² u_f,k /((D+1)φ), and the SUPG + LSIC velocity block
  //   V[(dτ Sr + ρ e dτ_c Dv)_ai u_f,k + ρ τ_c ∂_iN_a ∂_kN_b + τ ufg_a Dr_ik(b)
  //     + τ r_i ∂_kN_a/((D+1)φ)]
  // becomes T(a,i,k) + C(a,i) ∂_kN_b + s4_i ∂_kN_a + δ_ik s3_a (d0 + ρ ufg_b).
  const double beta = rho * cb * iphi;
  const double dtau_coef = -4.0 * tau * tau * tau / (hh * hh) * cb * iphi;
  const double dtauc_coef = re_h < 3.0 ? hh * hh / (6.0 * nu) * cb * iphi
                                       : (speed > 0 ? 0.5 * hh * cb * iphi / speed : 0.0);
  const double d0 = cb * (rho * k.alpha + rho * iphi * divu);
  const double cl_s = st.supg ? V * dtau_coef : 0.0;
  const double cl_l = st.lsic ? V * rho * e * dtauc_coef : 0.0;
  const double cd = V * rho * t_lsic;
  const double c2 = st.pspg ? V / rho * tau : 0.0;
  const double m_a = phi * V * cb;  // ∫ φ N_a
  // hs_b,i = h_b,i + s4_i (both multiply ∂_kN_a)
  double h[NB][D], hs[NB][D], s4[D];
  for (int i = 0; i < D; ++i) s4[i] = V * t_supg * cb * iphi * r[i];
  for (int b = 0; b < NB; ++b)
    for (int i = 0; i < D; ++i) {
      h[b][i] = mu * V * grad(i, b) - rho * c0 * iphi * (S[i] + c.u[b][i]);
      hs[b][i] = h[b][i] + s4[i];
    }
  double dgb[NB];  // d0 + ρ ufg_b
  for (int b = 0; b < NB; ++b) dgb[b] = d0 + rho * ufg[b];
  // Each velocity column kk of block (a, b), pressure row included, is
  //   col = Ta[kk] + Ca ∂_kN_b + Hb ∂_kN_a  (+ diag at row kk)
  // with Ta[kk] = (T(a,·,kk), P(a,kk)), Ca = (C(a,·), q_a), Hb = (hs_b, e_b): BS-wide vector
  // operations (the same sums, in the same order, as entry by entry).
  alignas(16) double H[NB][BS];
  for (int b = 0; b < NB; ++b) {
    for (int i = 0; i < D; ++i) H[b][i] = hs[b][i];
    H[b][D] = c2 * rho * ufg[b];
  }
  for (int a = 0; a < NB; ++a) {
    const double s3 = V * t_supg * ufg[a];
    alignas(16) double T[D][BS], C[BS];
    for (int i = 0; i < D; ++i) {
      const double s1 = cl_s * ufg[a] * r[i] + cl_l * grad(i, a);
      C[i] = cd * grad(i, a) + s3 * rho * uf[i];
      for (int kk = 0; kk < D; ++kk) T[kk][i] = s1 * uf[kk] + s3 * beta * G[i][kk];
    }
    const double mp = m_a + s3 * phi;  // velocity–pressure coupling
    // pressure rows: PSPG, P(a,k) + q_a ∂_kN_b + e_b ∂_kN_a
    const double c1 = st.pspg ? V / rho * dtau_coef * gr_r[a] : 0.0;
    C[D] = c2 * rho * ufg[a];
    for (int kk = 0; kk < D; ++kk) {
      double gG = 0.0;
      for (int i = 0; i < D; ++i) gG += grad(i, a) * G[i][kk];
      T[kk][D] = -V * cb * grad(kk, a) + c1 * uf[kk] + c2 * (beta * gG + d0 * grad(kk, a));
    }
    for (int b = 0; b < NB; ++b) {
      double hg = rho * k.alpha * c0 * (a == b ? 2.0 : 1.0), gg = 0.0;
      for (int j = 0; j < D; ++j) {
        hg += grad(j, a) * h[b][j];
        gg += grad(j, a) * grad(j, b);
      }
      const double diag = hg + s3 * dgb[b];
      double* blk = out.block(a, b);  // column-major: entry (i, kk) at kk·BS + i
      for (int kk = 0; kk < D; ++kk) {
        double* col = blk + kk * BS;
        const double gb = grad(kk, b), ga = grad(kk, a);
        for (int i = 0; i < BS; ++i) col[i] = T[kk][i] + C[i] * gb + H[b][i] * ga;
        col[kk] += diag;
      }
      double* pcol = blk + D * BS;  // pressure column
      for (int i = 0; i < D; ++i) pcol[i] = mp * grad(i, b);
      pcol[D] = c2 * phi * gg;
    }
  }
}

// -------------------------------------------------------------------------------------
// Cell kernel, axisymmetric (see the header)
// -------------------------------------------------------------------------------------
namespace {

inline double value_of(double x) {
  return x;
}
template <class T>
double value_of(const T& x) {
  return x.value();
}

/// The axisymmetric cell residual for dofs x[a·3 + c] (c = 2: p), in the interlaced order;
/// T = double (residual) or an AutoDiffScalar seeded with the unit directions (Jacobian).
template <class T>
void axisymmetric_residual(const CellData<2>& c, const KernelParams& k, const T* x, T* R) {
  constexpr int NB = 3, BS = 3;
  using std::sqrt;
  const double rho = k.rho, mu = k.mu, V = c.volume, hh = c.h, nu = mu / rho;
  const double gx = k.gravity[0], gr = k.gravity[1];  // gravity along the axis (g_r = 0 checked)
  auto grad = [&c](int i, int a) { return c.grad(i, a); };
  for (int l = 0; l < NB * BS; ++l) R[l] = T(0.0);
  // constant gradients: G_ij = ∂_j u_i, ∇p
  T G[2][2], gp[2];
  for (int i = 0; i < 2; ++i) {
    gp[i] = T(0.0);
    for (int j = 0; j < 2; ++j) G[i][j] = T(0.0);
  }
  for (int a = 0; a < NB; ++a)
    for (int i = 0; i < 2; ++i) {
      gp[i] += x[a * BS + 2] * grad(i, a);
      for (int j = 0; j < 2; ++j) G[i][j] += x[a * BS + i] * grad(j, a);
    }
  const T div2 = G[0][0] + G[1][1];
  T Dsym[2][2];  // 2μ D(u), in-plane
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) Dsym[i][j] = mu * (G[i][j] + G[j][i]);

  // ---- Galerkin terms, degree-4 rule ----
  static const std::vector<QuadraturePoint> rule = simplex_rule(2, 4);
  for (const auto& q : rule) {
    double N[NB], xq[2] = {0.0, 0.0};
    for (int a = 0; a < NB; ++a) {
      N[a] = q.bary[a];
      xq[0] += N[a] * c.x[a][0];
      xq[1] += N[a] * c.x[a][1];
    }
    const double r = xq[1], w = q.weight * V * r;
    T u[2];
    double hist[2] = {0.0, 0.0}, f[2] = {0.0, 0.0}, phidot = 0.0;
    for (int i = 0; i < 2; ++i) u[i] = T(0.0);
    for (int a = 0; a < NB; ++a) {
      for (int i = 0; i < 2; ++i) {
        u[i] += N[a] * x[a * BS + i];
        hist[i] += N[a] * c.hist(i, a);
        f[i] += N[a] * c.f(i, a);
      }
      phidot += N[a] * c.phidot[a];
    }
    Vec3 src = Vec3::Zero();
    double msrc = 0.0;
    if (k.momentum_source || k.mass_source) {
      const Vec3 X(xq[0], xq[1], 0.0);
      if (k.momentum_source) src = (*k.momentum_source)(X, k.time);
      if (k.mass_source) msrc = (*k.mass_source)(X, k.time);
    }
    const double g[2] = {gx, gr};
    T pw[2], F[2][2];
    for (int i = 0; i < 2; ++i) {
      pw[i] = rho * (k.alpha * u[i] - hist[i]) + gp[i] - rho * g[i] - f[i] - src[i];
      for (int j = 0; j < 2; ++j) F[i][j] = Dsym[i][j] - rho * u[i] * u[j];
    }
    const T hoop = 2.0 * mu * u[1] / (r * r);
    for (int a = 0; a < NB; ++a) {
      for (int i = 0; i < 2; ++i) {
        T v = N[a] * pw[i];
        for (int j = 0; j < 2; ++j) v += F[i][j] * grad(j, a);
        R[a * BS + i] += w * v;
      }
      R[a * BS + 1] += w * N[a] * hoop;
      R[a * BS + 2] += w * (N[a] * (phidot - msrc) - (grad(0, a) * u[0] + grad(1, a) * u[1]));
    }
  }

  // ---- stabilisation at the centroid, weight |K| r_c ----
  const Stabilisation& st = k.stab;
  if (!(st.pspg || st.supg || st.lsic)) return;
  const double cb = 1.0 / NB;
  double xc[2] = {0.0, 0.0}, bc[2] = {0.0, 0.0}, fc[2] = {0.0, 0.0}, phidot = 0.0;
  T uc[2] = {T(0.0), T(0.0)};
  for (int a = 0; a < NB; ++a) {
    for (int i = 0; i < 2; ++i) {
      xc[i] += cb * c.x[a][i];
      bc[i] += cb * c.hist(i, a);
      fc[i] += cb * c.f(i, a);
      uc[i] += cb * x[a * BS + i];
    }
    phidot += cb * c.phidot[a];
  }
  const double rc = xc[1], wc = V * rc;
  Vec3 src = Vec3::Zero();
  double msrc = 0.0;
  if (k.momentum_source || k.mass_source) {
    const Vec3 X(xc[0], xc[1], 0.0);
    if (k.momentum_source) src = (*k.momentum_source)(X, k.time);
    if (k.mass_source) msrc = (*k.mass_source)(X, k.time);
  }
  const T divc = div2 + uc[1] / rc;  // ∂_x u_x + ∂_r u_r + u_r/r
  const double g[2] = {gx, gr};
  T res[2];
  for (int i = 0; i < 2; ++i) {
    const T Gu = G[i][0] * uc[0] + G[i][1] * uc[1];
    res[i] = rho * (k.alpha * uc[i] - bc[i]) + rho * (Gu + uc[i] * divc) + gp[i] - rho * g[i] -
             fc[i] - src[i] - Dsym[i][1] / rc;
  }
  res[1] += 2.0 * mu * uc[1] / (rc * rc);
  const T speed2 = uc[0] * uc[0] + uc[1] * uc[1];
  T S = 4.0 * speed2 / (hh * hh) + (4.0 * nu / (hh * hh)) * (4.0 * nu / (hh * hh));
  if (k.inv_dt > 0.0) S += 4.0 * k.inv_dt * k.inv_dt;
  const T tau = 1.0 / sqrt(S);
  const double speed_v = std::sqrt(value_of(speed2));
  // τ_c = (h|u|/2) min(1, Re_h/3): h²|u|²/(12ν) below Re_h = 3
  const T tau_c = speed_v * hh / (2.0 * nu) < 3.0
                      ? T(hh * hh * speed2 / (12.0 * nu))
                      : (speed_v > 0.0 ? T(0.5 * hh * sqrt(speed2)) : T(0.0));
  const T e = divc + phidot - msrc;
  for (int a = 0; a < NB; ++a) {
    const T ufg = grad(0, a) * uc[0] + grad(1, a) * uc[1];
    for (int i = 0; i < 2; ++i) {
      const double divw = grad(i, a) + (i == 1 ? cb / rc : 0.0);
      if (st.supg) R[a * BS + i] += wc * tau * ufg * res[i];
      if (st.lsic) R[a * BS + i] += wc * rho * tau_c * e * divw;
    }
    if (st.pspg) R[a * BS + 2] += (wc / rho) * tau * (grad(0, a) * res[0] + grad(1, a) * res[1]);
  }
}

}  // namespace

void cell_kernel_axisymmetric(const CellData<2>& c, const KernelParams& k, ElemBlock<2>& out,
                              bool jacobian) {
  constexpr int N = ElemBlock<2>::N;  // 9 dofs
  double x[N];
  for (int a = 0; a < 3; ++a) {
    x[a * 3] = c.u(0, a);
    x[a * 3 + 1] = c.u(1, a);
    x[a * 3 + 2] = c.p[a];
  }
  if (!jacobian) {
    axisymmetric_residual<double>(c, k, x, out.r);
    return;
  }
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
  AD xa[N], R[N];
  for (int l = 0; l < N; ++l) xa[l] = AD(x[l], N, l);
  axisymmetric_residual<AD>(c, k, xa, R);
  for (int row = 0; row < N; ++row) {
    out.r[row] = R[row].value();
    const int a = row / 3, comp = row % 3;
    for (int col = 0; col < N; ++col) {
      const double d = R[row].derivatives().size() ? R[row].derivatives()[col] : 0.0;
      out.at(a, comp, col / 3, col % 3) = d;
    }
  }
}

template <int D>
void interlace(const ElemSystem<D>& in, ElemBlock<D>& out, bool jacobian) {
  constexpr int NB = D + 1, BS = D + 1;
  for (int a = 0; a < NB; ++a) {
    for (int i = 0; i < D; ++i) out.r[a * BS + i] = in.ru[a * D + i];
    out.r[a * BS + D] = in.rp[a];
  }
  if (!jacobian) return;
  for (int a = 0; a < NB; ++a)
    for (int b = 0; b < NB; ++b) {
      double* blk = out.block(a, b);  // column-major
      for (int kk = 0; kk < D; ++kk) {
        for (int i = 0; i < D; ++i) blk[kk * BS + i] = in.uu(a * D + i, b * D + kk);
        blk[kk * BS + D] = in.pu(a, b * D + kk);
      }
      for (int i = 0; i < D; ++i) blk[D * BS + i] = in.up(a * D + i, b);
      blk[D * BS + D] = in.pp(a, b);
    }
}

// -------------------------------------------------------------------------------------
// Facet kernel
// -------------------------------------------------------------------------------------
template <int D>
void facet_kernel(const CellData<D>& c, const FacetData<D>& f, const FacetCondition& bc,
                  const KernelParams& k, ElemSystem<D>& out, bool jacobian) {
  constexpr int NB = D + 1, P = D;
  using VecD = Eigen::Matrix<double, D, 1>;
  using MatD = Eigen::Matrix<double, D, D>;
  const double rho = k.rho, mu = k.mu;
  const VecD n = head<D>(bc.normal);
  const MatD nn = n * n.transpose();
  const MatD G = c.u * c.grad.transpose();
  const VecD gphi = c.grad * c.phi;
  const auto& pts = facet_points(D);
  const bool is_pressure = bc.kind == BoundaryKind::pressure;
  const bool is_slip = bc.kind == BoundaryKind::slip;
  const MatD Pm = is_slip ? nn : MatD::Identity();
  MatD Pi = mu / bc.h_n * (bc.c_n * nn);
  if (!is_slip) Pi += mu / bc.h_n * bc.c_t * (MatD::Identity() - nn);

  for (std::size_t qi = 0; qi < pts.size(); ++qi) {
    const auto [w, N, phi, iphi, u] = FacetPoint<D>(c, f, qi);
    const double pq = N.dot(c.p);
    const double un_u = u.dot(n);
    if (is_pressure) {
      const double dp = bc.p_ref[qi] - pq;
      const double upos = un_u > 0 ? un_u : 0.0;
      for (int a = 0; a < NB; ++a) {
        if (N[a] == 0.0) continue;
        for (int i = 0; i < D; ++i)
          out.R(a, i) += w * N[a] * (phi * dp * n[i] + rho * upos * u[i] * iphi);
        out.R(a, P) += w * N[a] * un_u;
        if (!jacobian) continue;
        for (int b2 = 0; b2 < NB; ++b2) {
          if (N[b2] == 0.0) continue;
          const double NN = w * N[a] * N[b2];
          for (int i = 0; i < D; ++i) {
            out.K(a, i, b2, P) += -NN * phi * n[i];
            if (upos > 0)
              for (int kk = 0; kk < D; ++kk)
                out.K(a, i, b2, kk) += NN * rho * iphi * (n[kk] * u[i] + (i == kk ? un_u : 0.0));
          }
          for (int kk = 0; kk < D; ++kk) out.K(a, P, b2, kk) += NN * n[kk];
        }
      }
      continue;
    }
    // wall / slip / inflow
    VecD ug = VecD::Zero();  // imposed superficial velocity u_Γ
    if (bc.kind == BoundaryKind::wall) ug = phi * head<D>(bc.value[qi]);
    if (bc.kind == BoundaryKind::inflow) ug = head<D>(bc.value[qi]);
    const double ugn = ug.dot(n);
    const MatD gv = G * iphi - u * gphi.transpose() * (iphi * iphi);
    const VecD tr = 2.0 * mu * phi * (0.5 * (gv + gv.transpose())) * n;  // 2μφD(u/φ)n
    const VecD cons = -(Pm * tr);
    const VecD pen = Pi * (u - ug);
    const VecD du = u - ug;
    const bool inflow = bc.kind == BoundaryKind::inflow;
    const double upos = inflow && ugn > 0 ? ugn : 0.0, uneg = inflow && ugn < 0 ? ugn : 0.0;
    Eigen::Matrix<double, D, NB> gb;
    for (int b2 = 0; b2 < NB; ++b2) gb.col(b2) = c.grad.col(b2) * iphi - N[b2] * gphi * iphi * iphi;
    const bool all_rows = bc.symmetric && !is_slip;  // −∫(u − u_Γ)·2μD(w)n tests every node
    for (int a = 0; a < NB; ++a) {
      if (N[a] == 0.0 && !all_rows) continue;  // every other term carries N_a
      const VecD ga = c.grad.col(a);
      const double gan = ga.dot(n);
      for (int i = 0; i < D; ++i) {
        double val = N[a] * (cons[i] + pen[i] + rho * iphi * (upos * u[i] + uneg * ug[i]));
        if (bc.symmetric && !is_slip) val -= mu * (du[i] * gan + du.dot(ga) * n[i]);
        out.R(a, i) += w * val;
      }
      if (inflow) out.R(a, P) += w * N[a] * ugn;
      if (!jacobian) continue;
      for (int b2 = 0; b2 < NB; ++b2) {
        const double gbn = gb.col(b2).dot(n);
        const VecD Pgb = Pm * gb.col(b2);
        for (int i = 0; i < D; ++i)
          for (int kk = 0; kk < D; ++kk) {
            double val = -N[a] * mu * phi * (Pm(i, kk) * gbn + Pgb[i] * n[kk]);
            val += N[a] * N[b2] * (Pi(i, kk) + (i == kk ? rho * iphi * upos : 0.0));
            if (bc.symmetric && !is_slip)
              val -= mu * N[b2] * ((i == kk ? gan : 0.0) + ga[kk] * n[i]);
            out.K(a, i, b2, kk) += w * val;
          }
      }
    }
  }
}

// -------------------------------------------------------------------------------------
// Facet kernel, uniform φ on the cell (see the header)
// -------------------------------------------------------------------------------------
template <int D>
void facet_kernel_uniform(const CellGeometry<D>& geo, const UniformCellState<D>& c,
                          const FacetData<D>& f, const FacetCondition& bc, const KernelParams& k,
                          ElemBlock<D>& out, bool jacobian) {
  constexpr int NB = D + 1, BS = D + 1, P = D;
  const double rho = k.rho, mu = k.mu, phi = c.phi, iphi = 1.0 / phi;
  const double* gr = geo.grad;  // ∇N_a = gr[a·D .. a·D + D)
  const auto& pts = facet_points(D);
  const auto& wts = facet_weights(D);
  const int nq = static_cast<int>(pts.size());
  const double F = f.measure;
  const double int_n = F / D;           // ∫_F N_a, a on the facet
  const double m0 = F / (D * (D + 1));  // ∫_F N_aN_b = m0 (1 + δ_ab), a, b on the facet
  double n[D];
  for (int i = 0; i < D; ++i) n[i] = bc.normal[i];
  // u at the quadrature points
  double uq[3][D];
  for (int q = 0; q < nq; ++q)
    for (int i = 0; i < D; ++i) {
      uq[q][i] = 0.0;
      for (int j = 0; j < D; ++j) uq[q][i] += pts[q][j] * c.u[f.local[j]][i];
    }
  auto r_add = [&out](int a, int comp) -> double& { return out.r[a * BS + comp]; };

  if (bc.kind == BoundaryKind::pressure) {
    // ∫ φ (p_ref − p) w·n + ∫ q u·n + ∫ ρ (u·n)⁺ u/φ·w, per quadrature point ((u·n)⁺ is not
    // polynomial); Jacobian: −φ n_i M_ab (p), n_k M_ab (continuity), ρ/φ (n_k u_i + δ_ik u·n)
    // on the points with u·n > 0
    double upos[3];
    for (int q = 0; q < nq; ++q) {
      const double w = wts[q] * F;
      double pq = 0.0, un = 0.0;
      for (int j = 0; j < D; ++j) pq += pts[q][j] * c.p[f.local[j]];
      for (int i = 0; i < D; ++i) un += uq[q][i] * n[i];
      upos[q] = un > 0 ? un : 0.0;
      const double dp = bc.p_ref[q] - pq;
      for (int j = 0; j < D; ++j) {
        const double wn = w * pts[q][j];
        const int a = f.local[j];
        for (int i = 0; i < D; ++i)
          r_add(a, i) += wn * (phi * dp * n[i] + rho * upos[q] * uq[q][i] * iphi);
        r_add(a, P) += wn * un;
      }
    }
    if (!jacobian) return;
    for (int ja = 0; ja < D; ++ja)
      for (int jb = 0; jb < D; ++jb) {
        const int a = f.local[ja], b = f.local[jb];
        double* blk = out.block(a, b);  // column-major: (i, kk) at kk·BS + i
        const double M = m0 * (ja == jb ? 2.0 : 1.0);
        for (int i = 0; i < D; ++i) blk[D * BS + i] += -M * phi * n[i];
        for (int kk = 0; kk < D; ++kk) blk[kk * BS + D] += M * n[kk];
        for (int q = 0; q < nq; ++q) {
          if (!(upos[q] > 0)) continue;
          const double NN = wts[q] * F * pts[q][ja] * pts[q][jb] * rho * iphi;
          for (int kk = 0; kk < D; ++kk)
            for (int i = 0; i < D; ++i)
              blk[kk * BS + i] += NN * (n[kk] * uq[q][i] + (i == kk ? upos[q] : 0.0));
        }
      }
    return;
  }

  // wall / slip / inflow, with ∇φ = 0: 2μφD(u/φ)n = μ(G + Gᵀ)n, constant on the facet
  const bool is_slip = bc.kind == BoundaryKind::slip;
  const bool inflow = bc.kind == BoundaryKind::inflow;
  const bool sym = bc.symmetric && !is_slip;
  double Pm[D][D], Pi[D][D];
  for (int i = 0; i < D; ++i)
    for (int kk = 0; kk < D; ++kk) {
      const double nn = n[i] * n[kk], id = i == kk ? 1.0 : 0.0;
      Pm[i][kk] = is_slip ? nn : id;
      Pi[i][kk] = mu / bc.h_n * (bc.c_n * nn + (is_slip ? 0.0 : bc.c_t * (id - nn)));
    }
  double G[D][D] = {};  // ∂_j u_i
  for (int a = 0; a < NB; ++a)
    for (int i = 0; i < D; ++i)
      for (int j = 0; j < D; ++j) G[i][j] += c.u[a][i] * gr[a * D + j];
  double tr[D], cons[D];
  for (int i = 0; i < D; ++i) {
    tr[i] = 0.0;
    for (int j = 0; j < D; ++j) tr[i] += mu * (G[i][j] + G[j][i]) * n[j];
  }
  for (int i = 0; i < D; ++i) {
    cons[i] = 0.0;
    for (int j = 0; j < D; ++j) cons[i] -= Pm[i][j] * tr[j];
  }
  // residual: per quadrature point (u_Γ is given there)
  double DU[D] = {}, upos[3];  // DU = ∫(u − u_Γ)
  for (int q = 0; q < nq; ++q) {
    const double w = wts[q] * F;
    double ug[D] = {}, ugn = 0.0;
    if (bc.kind == BoundaryKind::wall)
      for (int i = 0; i < D; ++i) ug[i] = phi * bc.value[q][i];
    if (inflow)
      for (int i = 0; i < D; ++i) ug[i] = bc.value[q][i];
    for (int i = 0; i < D; ++i) ugn += ug[i] * n[i];
    upos[q] = inflow && ugn > 0 ? ugn : 0.0;
    const double uneg = inflow && ugn < 0 ? ugn : 0.0;
    double du[D], v[D];
    for (int i = 0; i < D; ++i) {
      du[i] = uq[q][i] - ug[i];
      DU[i] += w * du[i];
    }
    for (int i = 0; i < D; ++i) {
      double pen = 0.0;
      for (int kk = 0; kk < D; ++kk) pen += Pi[i][kk] * du[kk];
      v[i] = cons[i] + pen + rho * iphi * (upos[q] * uq[q][i] + uneg * ug[i]);
    }
    for (int j = 0; j < D; ++j) {
      const double wn = w * pts[q][j];
      const int a = f.local[j];
      for (int i = 0; i < D; ++i) r_add(a, i) += wn * v[i];
      if (inflow) r_add(a, P) += wn * ugn;
    }
  }
  if (sym)  // −∫(u − u_Γ)·2μD(w)n, every node of the cell
    for (int a = 0; a < NB; ++a) {
      const double* ga = gr + a * D;
      double gan = 0.0, dug = 0.0;
      for (int i = 0; i < D; ++i) {
        gan += ga[i] * n[i];
        dug += DU[i] * ga[i];
      }
      for (int i = 0; i < D; ++i) r_add(a, i) -= mu * (DU[i] * gan + dug * n[i]);
    }
  if (!jacobian) return;
  // K(a,i; b,k) = −μ ∫N_a (Pm_ik ∇N_b·n + (Pm∇N_b)_i n_k)        (a on the facet, every b)
  //             + M_ab Pi_ik + δ_ik ρ/φ ∫(u_Γ·n)⁺ N_aN_b          (a, b on the facet)
  //             − μ ∫N_b (δ_ik ∇N_a·n + ∂_kN_a n_i)  (symmetric)  (every a, b on the facet)
  double Tb[NB][D][D];  // −μ ∫N_a (Pm_ik ∇N_b·n + (Pm∇N_b)_i n_k), the same for every a
  for (int b = 0; b < NB; ++b) {
    const double* gb = gr + b * D;
    double gbn = 0.0, Pgb[D];
    for (int i = 0; i < D; ++i) gbn += gb[i] * n[i];
    for (int i = 0; i < D; ++i) {
      Pgb[i] = 0.0;
      for (int j = 0; j < D; ++j) Pgb[i] += Pm[i][j] * gb[j];
    }
    for (int i = 0; i < D; ++i)
      for (int kk = 0; kk < D; ++kk)
        Tb[b][i][kk] = -mu * int_n * (Pm[i][kk] * gbn + Pgb[i] * n[kk]);
  }
  for (int ja = 0; ja < D; ++ja) {
    const int a = f.local[ja];
    for (int b = 0; b < NB; ++b) {
      double* blk = out.block(a, b);
      for (int kk = 0; kk < D; ++kk)
        for (int i = 0; i < D; ++i) blk[kk * BS + i] += Tb[b][i][kk];
    }
    for (int jb = 0; jb < D; ++jb) {
      const int b = f.local[jb];
      double* blk = out.block(a, b);
      double adv = 0.0;  // ρ/φ ∫(u_Γ·n)⁺ N_aN_b
      for (int q = 0; q < nq; ++q) adv += wts[q] * F * upos[q] * pts[q][ja] * pts[q][jb];
      adv *= rho * iphi;
      const double M = m0 * (ja == jb ? 2.0 : 1.0);
      for (int kk = 0; kk < D; ++kk)
        for (int i = 0; i < D; ++i) blk[kk * BS + i] += M * Pi[i][kk] + (i == kk ? adv : 0.0);
    }
  }
  if (sym)
    for (int a = 0; a < NB; ++a) {
      const double* ga = gr + a * D;
      double gan = 0.0;
      for (int i = 0; i < D; ++i) gan += ga[i] * n[i];
      for (int jb = 0; jb < D; ++jb) {
        double* blk = out.block(a, f.local[jb]);
        for (int kk = 0; kk < D; ++kk)
          for (int i = 0; i < D; ++i)
            blk[kk * BS + i] -= mu * int_n * ((i == kk ? gan : 0.0) + ga[kk] * n[i]);
      }
    }
}

template <int D>
void facet_traction(const CellData<D>& c, const FacetData<D>& f, const Vec3& normal, double mu,
                    Vec3& force, double& velocity_flux) {
  using VecD = Eigen::Matrix<double, D, 1>;
  using MatD = Eigen::Matrix<double, D, D>;
  const VecD n = head<D>(normal);
  const MatD G = c.u * c.grad.transpose();
  const VecD gphi = c.grad * c.phi;
  const auto& pts = facet_points(D);
  force.setZero();
  velocity_flux = 0.0;
  for (std::size_t qi = 0; qi < pts.size(); ++qi) {
    const auto [w, N, phi, iphi, u] = FacetPoint<D>(c, f, qi);
    const MatD gv = G * iphi - u * gphi.transpose() * (iphi * iphi);
    const VecD t = 2.0 * mu * phi * (0.5 * (gv + gv.transpose())) * n - phi * N.dot(c.p) * n;
    force.template head<D>() -= w * t;
    velocity_flux += w * u.dot(n);
  }
}

template void cell_kernel<2>(const CellData<2>&, const KernelParams&, ElemSystem<2>&, bool);
template void cell_kernel<3>(const CellData<3>&, const KernelParams&, ElemSystem<3>&, bool);
template void cell_kernel_uniform<2>(const CellGeometry<2>&, const UniformCellState<2>&,
                                     const KernelParams&, ElemBlock<2>&, bool);
template void cell_kernel_uniform<3>(const CellGeometry<3>&, const UniformCellState<3>&,
                                     const KernelParams&, ElemBlock<3>&, bool);
template void interlace<2>(const ElemSystem<2>&, ElemBlock<2>&, bool);
template void interlace<3>(const ElemSystem<3>&, ElemBlock<3>&, bool);
template void facet_kernel<2>(const CellData<2>&, const FacetData<2>&, const FacetCondition&,
                              const KernelParams&, ElemSystem<2>&, bool);
template void facet_kernel<3>(const CellData<3>&, const FacetData<3>&, const FacetCondition&,
                              const KernelParams&, ElemSystem<3>&, bool);
template void facet_kernel_uniform<2>(const CellGeometry<2>&, const UniformCellState<2>&,
                                      const FacetData<2>&, const FacetCondition&,
                                      const KernelParams&, ElemBlock<2>&, bool);
template void facet_kernel_uniform<3>(const CellGeometry<3>&, const UniformCellState<3>&,
                                      const FacetData<3>&, const FacetCondition&,
                                      const KernelParams&, ElemBlock<3>&, bool);
template void facet_traction<2>(const CellData<2>&, const FacetData<2>&, const Vec3&, double, Vec3&,
                                double&);
template void facet_traction<3>(const CellData<3>&, const FacetData<3>&, const Vec3&, double, Vec3&,
                                double&);

}  // namespace sortflow::fluid
