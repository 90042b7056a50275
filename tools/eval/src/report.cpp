#include "agriloc/eval/report.hpp"

#include <cstdio>
#include <stdexcept>

namespace agriloc::eval {
namespace {

std::string printf_str(const char* f, auto... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, args...);
  return buf;
}

std::string delta_text(const EvalOptions& o) {
  return printf_str("%g %s", o.delta, o.delta_unit == DeltaUnit::kMeters ? "m" : "frame(s)");
}

void json_stats(std::string& out, const Statistics& s) {
  out += printf_str("{\"max\":%.17g,\"mean\":%.17g,\"median\":%.17g,\"min\":%.17g,", s.max, s.mean, s.median, s.min);
  out += printf_str("\"rmse\":%.17g,\"sse\":%.17g,\"std\":%.17g,\"n\":%zu}", s.rmse, s.sse, s.std, s.n);
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += printf_str("\\u%04x", static_cast<unsigned>(c));
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

std::string format_table(const std::vector<LabelledResult>& results, int decimals) {
  if (results.empty()) throw std::invalid_argument("format_table: no results");
  std::string out;
  for (const LabelledResult& r : results) {
    const EvalResult& e = *r.result;
    out += printf_str("# %s%s%zu of %zu poses associated (max diff %g s), %s; APE: translation part; "
                      "RPE: translation part, delta %s, %zu consecutive pairs on the estimate\n",
                      r.label.c_str(), r.label.empty() ? "" : ": ", e.association.ref.size(),
                      e.association.max_pairs, e.options.max_diff_s,
                      e.alignment ? "SE(3) Umeyama alignment" : "no alignment", delta_text(e.options).c_str(),
                      e.rpe.errors.size());
  }
  const int width = 14;
  std::vector<std::string> heads;
  for (const char* metric : {"APE", "RPE"}) {
    for (const LabelledResult& r : results) heads.push_back(r.label.empty() ? metric : std::string(metric) + " " + r.label);
  }
  int w = width;
  for (const std::string& h : heads) w = std::max(w, static_cast<int>(h.size()) + 2);
  out += printf_str("%-11s", "Result [m]");
  for (const std::string& h : heads) out += printf_str("%*s", w, h.c_str());
  out += "\n";
  struct Row {
    const char* name;
    double Statistics::*field;
  };
  const Row rows[] = {{"Max", &Statistics::max},   {"Mean", &Statistics::mean}, {"Median", &Statistics::median},
                      {"Min", &Statistics::min},   {"RMSE", &Statistics::rmse}, {"SSE", &Statistics::sse},
                      {"Std", &Statistics::std}};
  for (const Row& row : rows) {
    out += printf_str("%-11s", row.name);
    for (const LabelledResult& r : results) out += printf_str("%*.*f", w, decimals, r.result->ape.stats.*row.field);
    for (const LabelledResult& r : results) out += printf_str("%*.*f", w, decimals, r.result->rpe.stats.*row.field);
    out += "\n";
  }
  return out;
}

std::string compare_table(const EvalResult& a, const EvalResult& b, const std::string& label_a,
                          const std::string& label_b, int decimals) {
  return format_table({{label_a, &a}, {label_b, &b}}, decimals);
}

std::string format_json(const std::vector<LabelledResult>& results) {
  std::string out = "{\"results\":[";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const EvalResult& e = *results[i].result;
    if (i > 0) out += ",";
    out += "{\"label\":" + json_string(results[i].label) + ",\"ape\":";
    json_stats(out, e.ape.stats);
    out += ",\"rpe\":";
    json_stats(out, e.rpe.stats);
    out += printf_str(",\"associated\":%zu,\"max_pairs\":%zu,\"rpe_pairs\":%zu", e.association.ref.size(),
                      e.association.max_pairs, e.rpe.errors.size());
    out += printf_str(",\"options\":{\"align\":%s,\"delta\":%.17g,\"delta_unit\":\"%s\",\"max_diff_s\":%.17g}",
                      e.options.align ? "true" : "false", e.options.delta,
                      e.options.delta_unit == DeltaUnit::kMeters ? "m" : "f", e.options.max_diff_s);
    if (e.alignment) {
      const auto& r = e.alignment->r;
      const auto& t = e.alignment->t;
      out += printf_str(",\"alignment\":{\"r\":[%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g],", r(0, 0),
                        r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2));
      out += printf_str("\"t\":[%.17g,%.17g,%.17g]}", t(0), t(1), t(2));
    }
    out += "}";
  }
  return out + "]}\n";
}

}  // namespace agriloc::eval
