// Atomic file output: the contents go to a temporary file in the destination's
// folder, which is flushed to disk and then renamed over the destination, so
// a reader sees either the old file or the complete new one, never a torn one.
// Thread-safe (each call uses its own unique temporary file).
#pragma once

#include <string>

namespace groundfusion {

/// Writes `contents` to `path` atomically. Throws std::runtime_error naming the
/// path and the system error if the folder is missing or not writable, or the
/// disk is full; the temporary file is removed in that case.
void writeFileAtomically(const std::string& path, const std::string& contents);

}  // namespace groundfusion
