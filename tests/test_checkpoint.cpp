// Checkpoint files: sections round-trip, a changed byte is refused, and a file of the previous
// format (11: byte-wise checksums) is still read. write_file_atomic's two ways of replacing a file.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "io/checkpoint.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/model/errors.hpp"
#include "temp_dir.hpp"

namespace {
std::string slurp(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void spit(const std::filesystem::path& f, const std::string& s) {
  std::ofstream(f, std::ios::binary) << s;
}
std::uint64_t u64_at(const std::string& b, std::size_t at) {
  std::uint64_t v;
  std::memcpy(&v, b.data() + at, 8);
  return v;
}

// Two sections: a short text and a body whose length is not a multiple of 8.
struct Sections {
  std::string a = "alpha", b;
  std::string got_a, got_b;
  Sections() {
    for (int k = 0; k < 1003; ++k) b.push_back(static_cast<char>(k * 37));
  }
  std::vector<pdf::CheckpointSection> list() {
    auto section = [](const std::string& name, std::string& src, std::string& dst) {
      return pdf::CheckpointSection{name, [&src](std::string& out) { out += src; },
                                    [&dst](const char*& p, const char* end) {
                                      dst.assign(p, end);
                                      p = end;
                                    }};
    };
    return {section("a", a, got_a), section("b", b, got_b)};
  }
};

// The file rewritten as format 11 would have written it: magic 'B', each section's checksum
// FNV-1a byte by byte.
std::string as_format_11(std::string f) {
  f[7] = 'B';
  std::size_t p = 8;
  while (p < f.size()) {
    p += 8 + u64_at(f, p);  // the name
    const std::uint64_t len = u64_at(f, p);
    p += 8;
    std::uint64_t h = 1469598103934665603ull;
    for (std::size_t k = 0; k < len; ++k) h = (h ^ static_cast<unsigned char>(f[p + k])) * 1099511628211ull;
    p += len;
    std::memcpy(f.data() + p, &h, 8);
    p += 8;
  }
  return f;
}
}  // namespace

TEST_CASE("checkpoint: round trip, a changed byte refused, format 11 still read") {
  const TempDir tmp("checkpoint");
  const auto file = tmp.path / "checkpoint.bin";
  Sections s;
  pdf::write_checkpoint(file, s.list());
  const std::string good = slurp(file);
  CHECK(good[7] == 'C');
  pdf::read_checkpoint(file, s.list());
  CHECK(s.got_a == s.a);
  CHECK(s.got_b == s.b);

  // Bytes of both sections' bodies changed one at a time (a sample of the second's, its last 8,
  // which lie in the zero-padded last word, and every byte of the first, shorter than a word):
  // each refused by its checksum.
  const std::size_t body_a = 8 + (8 + 1) + 8, body_b = body_a + s.a.size() + 8 + (8 + 1) + 8;
  std::vector<std::size_t> at;
  for (std::size_t k = 0; k < s.b.size(); k += 97) at.push_back(body_b + k);
  for (std::size_t k = s.b.size() - 8; k < s.b.size(); ++k) at.push_back(body_b + k);
  for (std::size_t k = 0; k < s.a.size(); ++k) at.push_back(body_a + k);
  auto refused = [&](std::string f, std::size_t pos) {
    f[pos] = static_cast<char>(f[pos] ^ 0x10);
    spit(file, f);
    bool threw = false;
    try {
      Sections t;
      pdf::read_checkpoint(file, t.list());
    } catch (const pdf::InputError& e) {
      threw = std::string(e.what()).find("checksum") != std::string::npos;
    }
    return threw;
  };
  for (const std::size_t pos : at) CHECK(refused(good, pos));

  const std::string old_format = as_format_11(good);
  spit(file, old_format);
  Sections old;
  old.a = old.b = "";
  pdf::read_checkpoint(file, old.list());
  CHECK(old.got_a == s.a);
  CHECK(old.got_b == s.b);
  for (const std::size_t pos : {body_a + 1, body_b + 500, body_b + s.b.size() - 1}) CHECK(refused(old_format, pos));
  // A format-12 file with format 11's magic (its word checksums) is refused, and another magic.
  std::string mixed = good;
  mixed[7] = 'B';
  spit(file, mixed);
  CHECK_THROWS_AS(pdf::read_checkpoint(file, s.list()), pdf::InputError);
  mixed[7] = 'A';
  spit(file, mixed);
  CHECK_THROWS_AS(pdf::read_checkpoint(file, s.list()), pdf::InputError);
}

TEST_CASE("write_file_atomic: both ways of replacing a file leave the new content and no temp file") {
  TempDir d("atomic");
  const auto f = d.path / "crack_growth.csv";
  auto files = [&] {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(d.path)) n += e.is_regular_file() || e.is_symlink();
    return n;
  };
  for (const pdf::Replace how : {pdf::Replace::durable, pdf::Replace::rebuildable}) {
    CAPTURE(static_cast<int>(how));
    pdf::write_file_atomic(f, std::string("first\n"), how);  // no file yet: a plain rename
    CHECK(slurp(f) == "first\n");
    pdf::write_file_atomic(f, std::string("second, longer\n"), how);  // over the old one
    CHECK(slurp(f) == "second, longer\n");
    CHECK(files() == 1);
    std::filesystem::remove(f);
  }
  // A symlink under the name is replaced by the file (as rename does); its target is untouched.
  const auto target = d.path / "elsewhere.txt";
  spit(target, "theirs\n");
  std::filesystem::create_symlink(target, f);
  pdf::write_file_atomic(f, std::string("ours\n"), pdf::Replace::rebuildable);
  CHECK_FALSE(std::filesystem::is_symlink(f));
  CHECK(slurp(f) == "ours\n");
  CHECK(slurp(target) == "theirs\n");
  CHECK(files() == 2);
  // A directory under the name: an error naming the file, the directory kept, no temp file left.
  const auto dir = d.path / "damage.pvd";
  std::filesystem::create_directory(dir);
  std::string msg;
  try {
    pdf::write_file_atomic(dir, std::string("x"), pdf::Replace::rebuildable);
  } catch (const std::exception& e) {
    msg = e.what();
  }
  CHECK(msg.find("damage.pvd") != std::string::npos);
  CHECK(std::filesystem::is_directory(dir));
  CHECK(files() == 2);
}
