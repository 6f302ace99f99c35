// JSON text of the analysis report.
#include "bnr/analysis/json_text.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace bnr::analysis::json {

std::string number(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

std::string escape(const std::string& s) {
    std::string r;
    for (const char ch : s) {
        const auto u = static_cast<unsigned char>(ch);
        if (ch == '"' || ch == '\\') {
            r += '\\';
            r += ch;
        } else if (u < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", u);
            r += buf;
        } else {
            r += ch;
        }
    }
    return r;
}

double ratio(double a, double b) { return b != 0.0 ? a / b : std::numeric_limits<double>::quiet_NaN(); }

std::string metrics(const ErrorMetrics& m) {
    std::ostringstream s;
    s << "{\"mse\": " << number(m.mse) << ", \"pmse_s1\": " << number(m.pmse_s1)
      << ", \"pmse_s1_48\": " << number(m.pmse_s1_48) << ", \"pmse_s2\": " << number(m.pmse_s2)
      << ", \"lf_010\": " << number(m.lf_010) << ", \"lf_025\": " << number(m.lf_025)
      << ", \"hf_lf_db\": " << number(m.hf_lf_db) << ", \"pixels\": " << m.pixels << "}";
    return s.str();
}

}  // namespace bnr::analysis::json
