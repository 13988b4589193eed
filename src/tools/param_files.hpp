// The files derived from the parameter tables (the core's, the nodelet's, the fusion
// nodelet's): cfg/HFSD.cfg, config/hfsd.yaml and the README's parameter tables. Written by
// hfsd_gen_params (./scripts/gen_params.sh); test_params checks that the checked-in files are
// what these functions write.
#pragma once

#include <string>

namespace hfsd {
namespace param_files {

/// cfg/HFSD.cfg: every live row of the nodelet's table (type, default, description, the
/// choices as an enum). No min/max: dynamic_reconfigure would clamp an out-of-range value
/// before the nodelet sees it; the nodelet refuses it instead and publishes the table's ranges
/// in the description (rangesOf), which rqt_reconfigure shows.
std::string dynamicReconfigure();

/// config/hfsd.yaml: every row of the nodelet's table with its default.
std::string yaml();

/// `readme` with the text between each `<!-- params:begin GROUP... -->` and the next
/// `<!-- params:end -->` replaced by the table of those groups' rows (groups of the nodelet's
/// table, or "fusion"). Throws std::runtime_error for an unknown group or an unclosed marker.
std::string updateMarkdown(const std::string& readme);

/// The Markdown table of `groups` (separated by spaces).
std::string markdownTable(const std::string& groups);

/// `meaning` as plain ASCII text: no backticks, the Greek letters and symbols spelt out.
std::string plainText(const std::string& meaning);

}  // namespace param_files
}  // namespace hfsd
