// First, before any Eigen header: silences a GCC false positive (eigen.h).
#include "orchestrator/calibrate/eigen.h"
// clang-format off
#include "orchestrator/calibrate/anova.h"
// clang-format on

#include <algorithm>
#include <boost/math/distributions/fisher_f.hpp>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace tetragel::calibrate {

namespace {

std::string type_name(SumOfSquares t) { return t == SumOfSquares::kTypeII ? "II" : "III"; }

struct Fit {
  double rss = 0.0;
  Eigen::VectorXd beta;
  Eigen::Index rank = 0;
};

// Least squares by column-pivoted QR; the rank tells whether the columns are separable.
Fit least_squares(const Eigen::MatrixXd& x, const Eigen::VectorXd& y) {
  Fit fit;
  if (x.cols() == 0) {
    fit.rss = y.squaredNorm();
    return fit;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
  qr.setThreshold(1e-10);
  fit.rank = qr.rank();
  fit.beta = qr.solve(y);
  fit.rss = (y - x * fit.beta).squaredNorm();
  return fit;
}

Eigen::MatrixXd columns(const Eigen::MatrixXd& x, const std::vector<Eigen::Index>& keep) {
  Eigen::MatrixXd out(x.rows(), static_cast<Eigen::Index>(keep.size()));
  for (std::size_t c = 0; c < keep.size(); ++c)
    out.col(static_cast<Eigen::Index>(c)) = x.col(keep[c]);
  return out;
}

bool contains(const AnovaTerm& t, std::size_t factor) {
  return std::find(t.factors.begin(), t.factors.end(), factor) != t.factors.end();
}

}  // namespace

AnovaTable anova_two_factor(std::span<const std::vector<double>> coded,
                            std::span<const std::string> factor_names,
                            std::span<const std::optional<double>> response, SumOfSquares type) {
  const std::size_t k = factor_names.size();
  if (k == 0) throw std::invalid_argument("anova: no factors");
  if (coded.size() != response.size())
    throw std::invalid_argument("anova: " + std::to_string(coded.size()) + " runs but " +
                                std::to_string(response.size()) + " responses");
  AnovaTable table;
  table.type = type;
  table.factors.assign(factor_names.begin(), factor_names.end());
  table.runs = coded.size();
  for (std::size_t i = 0; i < k; ++i) {
    AnovaTerm t;
    t.name = factor_names[i];
    t.factors = {i};
    table.terms.push_back(t);
  }
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t j = i + 1; j < k; ++j) {
      AnovaTerm t;
      t.name = factor_names[i] + ":" + factor_names[j];
      t.factors = {i, j};
      table.terms.push_back(t);
    }

  std::vector<std::size_t> used;
  for (std::size_t r = 0; r < coded.size(); ++r) {
    if (coded[r].size() != k)
      throw std::invalid_argument("anova: run " + std::to_string(r) + " has " +
                                  std::to_string(coded[r].size()) + " levels for " +
                                  std::to_string(k) + " factors");
    for (double c : coded[r])
      if (!std::isfinite(c)) throw std::invalid_argument("anova: non-finite coded level");
    if (!response[r]) continue;
    if (!std::isfinite(*response[r]))
      throw std::invalid_argument("anova: non-finite response in run " + std::to_string(r) +
                                  " (mark failed runs as missing)");
    used.push_back(r);
  }
  table.missing = table.runs - used.size();

  const auto n = static_cast<Eigen::Index>(used.size());
  const auto p = static_cast<Eigen::Index>(1 + table.terms.size());
  if (n <= p)
    throw std::domain_error("anova: " + std::to_string(n) + " runs with a response for " +
                            std::to_string(p) +
                            " model terms (intercept, main effects, two-factor interactions) "
                            "leave no residual degree of freedom");
  Eigen::MatrixXd x(n, p);
  Eigen::VectorXd y(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    const std::vector<double>& c = coded[used[static_cast<std::size_t>(r)]];
    y(r) = *response[used[static_cast<std::size_t>(r)]];
    x(r, 0) = 1.0;
    for (std::size_t t = 0; t < table.terms.size(); ++t) {
      double v = 1.0;
      for (std::size_t f : table.terms[t].factors) v *= c[f];
      x(r, static_cast<Eigen::Index>(t + 1)) = v;
    }
  }

  const Fit full = least_squares(x, y);
  if (full.rank < p)
    throw std::domain_error("anova: the runs with a response do not separate the " +
                            std::to_string(p) + " model terms (rank " + std::to_string(full.rank) +
                            "); too many failed runs");
  table.intercept = full.beta(0);
  table.ss_residual = full.rss;
  table.df_residual = static_cast<std::size_t>(n - p);
  table.ms_residual = table.ss_residual / static_cast<double>(table.df_residual);
  table.ss_total = (y.array() - y.mean()).square().sum();
  table.r_squared = table.ss_total > 0.0 ? 1.0 - table.ss_residual / table.ss_total : 0.0;

  // Term t sits in model column t + 1.
  auto rss_without = [&](auto&& drop) {
    std::vector<Eigen::Index> keep{0};
    for (std::size_t u = 0; u < table.terms.size(); ++u)
      if (!drop(u)) keep.push_back(static_cast<Eigen::Index>(u + 1));
    return least_squares(columns(x, keep), y).rss;
  };
  const boost::math::fisher_f_distribution<double> fdist(1.0,
                                                         static_cast<double>(table.df_residual));
  for (std::size_t t = 0; t < table.terms.size(); ++t) {
    AnovaTerm& term = table.terms[t];
    term.coefficient = full.beta(static_cast<Eigen::Index>(t + 1));
    term.effect = 2.0 * term.coefficient;
    if (type == SumOfSquares::kTypeII && term.factors.size() == 1) {
      // The main effect given every term that does not contain its factor.
      const std::size_t f = term.factors[0];
      const double base =
          rss_without([&](std::size_t u) { return u != t && contains(table.terms[u], f); });
      const double reduced =
          rss_without([&](std::size_t u) { return contains(table.terms[u], f); });
      term.ss = reduced - base;
    } else {
      term.ss = rss_without([&](std::size_t u) { return u == t; }) - full.rss;
    }
    term.ss = std::max(term.ss, 0.0);  // round-off on a term with no effect
    term.ms = term.ss / static_cast<double>(term.df);
    term.f =
        table.ms_residual > 0.0 ? term.ms / table.ms_residual : (term.ms > 0.0 ? INFINITY : 0.0);
    term.p = std::isinf(term.f) ? 0.0 : boost::math::cdf(boost::math::complement(fdist, term.f));
  }
  return table;
}

AnovaTable anova_two_factor(const FactorialDesign& design,
                            std::span<const std::optional<double>> response, SumOfSquares type) {
  std::vector<std::string> names;
  for (const Parameter& p : design.parameters) names.push_back(p.name);
  return anova_two_factor(design.coded, names, response, type);
}

std::vector<std::string> significant_parameters(const AnovaTable& table, double alpha) {
  std::vector<bool> significant(table.factors.size(), false);
  for (const AnovaTerm& t : table.terms)
    if (t.p <= alpha)
      for (std::size_t f : t.factors) significant.at(f) = true;
  std::vector<std::string> out;
  for (std::size_t f = 0; f < table.factors.size(); ++f)
    if (significant[f]) out.push_back(table.factors[f]);
  return out;
}

void to_json(nlohmann::json& j, const AnovaTable& t) {
  nlohmann::json terms = nlohmann::json::array();
  for (const AnovaTerm& term : t.terms)
    terms.push_back({{"name", term.name},
                     {"factors", term.factors},
                     {"coefficient", term.coefficient},
                     {"effect", term.effect},
                     {"ss", term.ss},
                     {"df", term.df},
                     {"ms", term.ms},
                     {"f", term.f},
                     {"p", term.p}});
  j = nlohmann::json{
      {"sum_of_squares", "type " + type_name(t.type)},
      {"factors", t.factors},
      {"runs", t.runs},
      {"missing", t.missing},
      {"intercept", t.intercept},
      {"terms", terms},
      {"residual", {{"ss", t.ss_residual}, {"df", t.df_residual}, {"ms", t.ms_residual}}},
      {"ss_total", t.ss_total},
      {"r_squared", t.r_squared}};
  // An F of +inf (zero residual) is not JSON; it is stored as null and read back as +inf.
  for (auto& term : j["terms"])
    if (std::isinf(term["f"].get<double>())) term["f"] = nullptr;
}

void from_json(const nlohmann::json& j, AnovaTable& t) {
  const std::string type = j.at("sum_of_squares").get<std::string>();
  if (type == "type II")
    t.type = SumOfSquares::kTypeII;
  else if (type == "type III")
    t.type = SumOfSquares::kTypeIII;
  else
    throw std::invalid_argument("anova table: unknown sum_of_squares '" + type + "'");
  j.at("factors").get_to(t.factors);
  j.at("runs").get_to(t.runs);
  j.at("missing").get_to(t.missing);
  j.at("intercept").get_to(t.intercept);
  t.terms.clear();
  for (const auto& jt : j.at("terms")) {
    AnovaTerm term;
    jt.at("name").get_to(term.name);
    jt.at("factors").get_to(term.factors);
    jt.at("coefficient").get_to(term.coefficient);
    jt.at("effect").get_to(term.effect);
    jt.at("ss").get_to(term.ss);
    jt.at("df").get_to(term.df);
    jt.at("ms").get_to(term.ms);
    term.f = jt.at("f").is_null() ? INFINITY : jt.at("f").get<double>();
    jt.at("p").get_to(term.p);
    t.terms.push_back(term);
  }
  const auto& res = j.at("residual");
  res.at("ss").get_to(t.ss_residual);
  res.at("df").get_to(t.df_residual);
  res.at("ms").get_to(t.ms_residual);
  j.at("ss_total").get_to(t.ss_total);
  j.at("r_squared").get_to(t.r_squared);
}

std::string format_table(const AnovaTable& t) {
  std::size_t width = 8;
  for (const AnovaTerm& term : t.terms) width = std::max(width, term.name.size() + 2);
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "ANOVA (type %s SS), %zu of %zu runs with a response\n",
                type_name(t.type).c_str(), t.runs - t.missing, t.runs);
  out += line;
  std::snprintf(line, sizeof line, "%-*s %12s %14s %4s %14s %10s %10s\n", static_cast<int>(width),
                "term", "effect", "SS", "df", "MS", "F", "p");
  out += line;
  for (const AnovaTerm& term : t.terms) {
    std::snprintf(line, sizeof line, "%-*s %12.5g %14.6g %4zu %14.6g %10.4g %10.3g%s\n",
                  static_cast<int>(width), term.name.c_str(), term.effect, term.ss, term.df,
                  term.ms, term.f, term.p, term.p <= 0.05 ? " *" : "");
    out += line;
  }
  std::snprintf(line, sizeof line, "%-*s %12s %14.6g %4zu %14.6g\n", static_cast<int>(width),
                "residual", "", t.ss_residual, t.df_residual, t.ms_residual);
  out += line;
  std::snprintf(line, sizeof line, "%-*s %12s %14.6g %4zu   R^2 = %.4f\n", static_cast<int>(width),
                "total", "", t.ss_total, t.runs - t.missing - 1, t.r_squared);
  out += line;
  return out;
}

}  // namespace tetragel::calibrate
