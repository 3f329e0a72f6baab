#pragma once
// The generated part of docs/servo-results.md: seed 001's numbers beside the project's.

#include <filesystem>
#include <string>

namespace balancer {

/// Markdown of the study (deterministic). With a figures directory, also writes its PNGs there
/// (Nyquist plots with the -1/N locus for both example plants, the step responses).
[[nodiscard]] std::string servo_results_markdown(const std::filesystem::path& figures = {});

}  // namespace balancer
