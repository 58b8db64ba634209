#pragma once
// The Slurm engine of `lidarloc sweep --engine slurm`: the pending cells as one job array
// (a task per cell, or per chunk of cells where the plan is larger than the cluster's
// MaxArraySize), the simulated drives and the localization cells' maps as an array before
// it, and an aggregation job
// after it; then it waits and shows progress (or returns at once with --no-wait). The
// jobs run `lidarloc sweep --slurm-task KIND --out DIR` on the nodes. See docs/sweep.md.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>
#include <vector>

#include "app/sweep/sweep_folder.h"

namespace lidarloc::app::slurm_engine {

struct SlurmOptions {
  std::vector<std::string> sbatch_options;  // --slurm-option: given to every sbatch as they are
  unsigned max_running = 0;                 // --jobs: tasks of an array run at a time (0: as Slurm allows)
  bool wait = true;                         // false: --no-wait
};

// Refuses the folder while the Slurm jobs of an earlier sweep (its slurm/jobs.json) are
// queued or running: they write into it.
void refuseWhileJobsLive(const sweep_folder::SweepFolder& folder);

// Submits the pending cells (and the drives and maps they need) and, unless --no-wait,
// waits for the jobs and writes the summary.
void runOnSlurm(sweep_folder::SweepFolder& folder, const sweep_folder::ExpandedPlan& plan,
                const std::vector<std::size_t>& pending, const CLI::App& simulate, const SlurmOptions& options);

// What a job of the sweep runs on a node: "drives" and "cells" (the array task
// $SLURM_ARRAY_TASK_ID), or "collect" (records the cells their tasks left unfinished, and
// writes the summary).
void runSlurmTask(const std::string& kind, const std::filesystem::path& dir, const CLI::App& simulate);

}  // namespace lidarloc::app::slurm_engine
