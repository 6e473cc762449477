#include "io/checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/io/output.hpp"
#include "model/bytes.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
// Format 12: format 11 with each section's checksum over 8-byte words (checksum_words, an eighth
// of the byte-wise steps; format 11's byte-wise files are still read). Format 11: format 10 plus the end-of-life fields (stop reason, pop-ins, per record the bonds
// broken by cause, energy, G and reaction) and the holes a crack entered. Format 10: format 9 plus the chord factor's first-solves count (the refactorisation rule with
// the tip patch). Format 9: format 8 plus auto's choice in the solver section. Format 8: format 7 plus the
// crack paths and the block position (format 7: named sections,
// each owner writing its own, each with a checksum; format 6 had
// none; format 5: one block of raw structs).
constexpr char kMagic[8] = {'P', 'D', 'F', 'C', 'K', 'P', 'T', 'C'};
constexpr char kBytewiseFormat = 'B';  // format 11: read with checksum_bytes

// FNV-1a, 64 bits: a changed byte of a section is refused rather than resumed from.
std::uint64_t checksum_bytes(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}
// The same step over 8-byte words (the last one zero-padded), then the length: each step is a
// bijection of the hash and injective in its word, so a change within one word is always refused.
std::uint64_t checksum_words(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  std::size_t i = 0;
  for (; i + 8 <= s.size(); i += 8) {
    std::uint64_t w;
    std::memcpy(&w, s.data() + i, 8);
    h = (h ^ w) * 1099511628211ull;
  }
  std::uint64_t w = 0;
  std::memcpy(&w, s.data() + i, s.size() - i);
  h = (h ^ w) * 1099511628211ull;
  return (h ^ s.size()) * 1099511628211ull;
}
}  // namespace

void write_checkpoint(const fs::path& file, const std::vector<CheckpointSection>& sections, std::string* scratch) {
  std::string local;
  std::string& body = scratch ? *scratch : local;
  write_file_atomic(file, [&](std::ostream& out) {
    out.write(kMagic, sizeof kMagic);
    for (const auto& s : sections) {
      body.clear();
      s.save(body);
      std::string head;  // what bytes::Writer::str writes for the name, then the body's length
      bytes::Writer w{head};
      w.str(s.name);
      w.pod<std::uint64_t>(body.size());
      const std::uint64_t sum = checksum_words(body);
      out.write(head.data(), static_cast<std::streamsize>(head.size()));
      out.write(body.data(), static_cast<std::streamsize>(body.size()));
      out.write(reinterpret_cast<const char*>(&sum), sizeof sum);
    }
  });
}

void read_checkpoint(const fs::path& file, const std::vector<CheckpointSection>& sections) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw InputError(fmt::format("--resume: no checkpoint {} (fatigue runs write one every "
                                 "output.checkpoint_every steps and at the end)", file.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string b = ss.str();
  const char* p = b.data();
  const char* end = p + b.size();
  try {
    const bool bytewise = b.size() >= sizeof kMagic && std::memcmp(p, kMagic, sizeof kMagic - 1) == 0 &&
                          p[sizeof kMagic - 1] == kBytewiseFormat;
    if (!bytewise && (b.size() < sizeof kMagic || std::memcmp(p, kMagic, sizeof kMagic) != 0))
      throw std::runtime_error(b.size() >= sizeof kMagic && std::memcmp(p, kMagic, sizeof kMagic - 1) == 0
                                   ? fmt::format("it was written by another pdfatigue (checkpoint format {:?}, this one "
                                                 "reads {:?} and {:?}); rerun without --resume", p[7], kMagic[7], kBytewiseFormat)
                                   : "not a pdfatigue checkpoint");
    p += sizeof kMagic;
    bytes::Reader r{p, end};
    for (const auto& s : sections) {
      const std::string got = r.str();
      if (got != s.name) throw std::runtime_error(fmt::format("section \"{}\" where \"{}\" belongs", got, s.name));
      const std::string body = r.str();
      if (r.pod<std::uint64_t>() != (bytewise ? checksum_bytes(body) : checksum_words(body)))
        throw std::runtime_error(fmt::format("section \"{}\" does not match its checksum (the file is corrupt)", s.name));
      const char* q = body.data();
      const char* qend = q + body.size();
      s.load(q, qend);
      if (q != qend) throw std::runtime_error(fmt::format("section \"{}\" has trailing bytes", s.name));
    }
    if (p != end) throw std::runtime_error("trailing bytes");
  } catch (const std::exception& e) {  // runtime_error, SolverError, bad_alloc / length_error on corrupt sizes
    throw InputError(fmt::format("--resume: cannot use checkpoint {}: {}", file.string(), e.what()));
  }
}

}  // namespace pdf
