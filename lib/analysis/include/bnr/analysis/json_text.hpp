#pragma once
// JSON text of the analysis report, shared with the CLI (examples/cli/common.hpp forwards to it).
#include <string>

#include "bnr/analysis/metrics.hpp"

namespace bnr::analysis::json {

// %.9g; null for NaN / Inf.
std::string number(double v);
// Escaped, without the quotes.
std::string escape(const std::string& s);
// a / b, NaN when b is 0.
double ratio(double a, double b);
// The ErrorMetrics as one JSON object.
std::string metrics(const ErrorMetrics& m);

}  // namespace bnr::analysis::json
