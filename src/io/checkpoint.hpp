// Checkpoint files: a magic with the format version (this one and, read only, the one before),
// then named sections, each written and
// read by the component that owns its state (the fatigue loop lists them: src/fatigue/fatigue.cpp).
// Each section is its name, its length, its bytes (bytes.hpp) and a checksum of them. A reader
// refuses another format, a section it does not expect, one whose checksum does not match or
// that its reader does not consume exactly, and trailing bytes. Same machine and build only (raw little-endian values).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace pdf {

struct CheckpointSection {
  std::string name;
  std::function<void(std::string& out)> save;
  // Throws std::runtime_error (or any std::exception) on bytes that do not fit.
  std::function<void(const char*& p, const char* end)> load;
};

// Writes `sections` in order to `file` atomically (temporary file, then rename), each straight
// to the file from one buffer: `scratch` when given (a caller that writes many checkpoints keeps
// it, so a large state is not laid out in fresh memory, a page fault per 4 KiB, every time).
void write_checkpoint(const std::filesystem::path& file, const std::vector<CheckpointSection>& sections,
                      std::string* scratch = nullptr);
// Reads `file` section by section, in the same order; throws InputError naming the file and the
// cause if it is missing, of another format, or any section's reader refuses its bytes.
void read_checkpoint(const std::filesystem::path& file, const std::vector<CheckpointSection>& sections);

}  // namespace pdf
