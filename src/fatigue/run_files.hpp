// The files of one fatigue run (fatigue.hpp), so the loop only says when: DIR/crack_growth.csv
// and DIR/crack_path.csv rewritten after every record, the VTU series and its damage.pvd, and
// DIR/checkpoint.bin with one section per owner of the state (the scene it belongs to, the model,
// the run's records, the fatigue state, the crack paths, the solver). Every file is written
// atomically (output.hpp). With an empty directory nothing is written and every call but
// resume() is a no-op. Single threaded; call between solves.
#pragma once

#include <filesystem>
#include <string>

#include "pdfatigue/fatigue/crack_paths.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/io/output.hpp"

namespace pdf {

// What a checkpoint restores besides the model: the loop's own state, owned by the loop.
struct RunParts {
  Model& m;
  FatigueState& st;
  FatigueRun& run;
  CrackPaths& cracks;
  SolverState& solver;
};

class RunFiles {
 public:
  RunFiles(const Model& m, std::filesystem::path dir);

  // Appends the record's row to crack_growth.csv and the tips' rows to crack_path.csv and
  // rewrites both.
  void record(const FatigueRecord& r, const CrackPaths& cracks);
  // damage_NNNNN.vtu of the model's state (time = N) and its PVD entry, if output.vtu.
  void snapshot(const FatigueRecord& r, const Model& m, const FatigueState& st, double lambda);
  // checkpoint.bin of the whole state.
  void checkpoint(const RunParts& s);
  // Restores every part from checkpoint.bin (the CSVs' and the PVD's contents too: snapshots
  // written after the checkpoint are dropped from the PVD; they are redone); restore_files writes
  // them. Throws InputError naming the file if it is missing or does not fit.
  void resume(const RunParts& s);
  // After a resume that goes on: crack_growth.csv, crack_path.csv and the .pvd rewritten to the
  // checkpoint's records (a run killed after its checkpoint wrote rows beyond it). A refused
  // resume does not call it: the folder stays as it is.
  void restore_files();
  // The refusal of a --resume whose checkpoint's run, at record r, is stopped by `again`: what
  // stops it and which key would let it go on.
  static std::string finished_message(const std::filesystem::path& dir, const FatigueRecord& r, StopReason again,
                                      const FatigueConfig& fc);
  // The wall time of the parts of the run before a resume [s] (0 for a fresh run).
  double wall_offset() const { return wall_offset_; }

 private:
  const Model& m_;
  const std::filesystem::path dir_;
  const bool files_, vtu_;
  PvdSeries pvd_;
  SnapshotCells cells_;  // the snapshots' grid squares (built once, if output.vtu)
  std::string csv_, path_csv_;
  std::string ckpt_buffer_;  // write_checkpoint's section buffer, kept between checkpoints
  double wall_offset_ = 0.0;
};

}  // namespace pdf
