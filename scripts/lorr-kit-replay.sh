#!/usr/bin/env bash
# Replay a rhoplan output of a League of Robot Runners 2024 problem in the competition's own
# simulator (MAPF-Competition/Start-Kit, tag v2.1.2) and compare the two output files field
# by field (plannerTimes apart). Needs git, cmake, a C++ compiler, Boost and python3.
#
#     scripts/lorr-kit-replay.sh PROBLEM.json OUTPUT.json [KIT_DIR]
#
# PROBLEM.json: the problem (2024 edition); OUTPUT.json: `rhoplan lorr run PROBLEM --out
# OUTPUT.json`. KIT_DIR (default: target/start-kit-v2.1.2) holds the kit, cloned (from
# START_KIT_URL, default GitHub) and built once; its entry's compute() is replaced by one
# that hands the simulator OUTPUT's plannerPaths and plannerSchedule step by step. The simulator runs with a time limit of an
# hour a step, so that reading OUTPUT at the first step is not a timeout. Exit 0 when the
# files agree, 1 when they do not.
set -euo pipefail

problem=$(realpath "$1")
output=$(realpath "$2")
kit=${3:-target/start-kit-v2.1.2}
# Where the kit is cloned from (a local mirror, for a machine without GitHub).
url=${START_KIT_URL:-https://github.com/MAPF-Competition/Start-Kit}

if [ ! -x "$kit/build/lifelong" ]; then
    if [ ! -d "$kit" ]; then
        git clone -q --depth 1 --branch v2.1.2 "$url" "$kit"
    fi
    python3 - "$kit/src/Entry.cpp" <<'PY'
import sys
path = sys.argv[1]
source = open(path).read()
start = source.index("void Entry::compute(")
end = source.index("// Set the next goal locations")
replay = r'''#include "nlohmann/json.hpp"
#include <cstdlib>
#include <fstream>
// rhoplan's replay: the actions and proposals of the output named by RHOPLAN_SOLUTION.
static std::vector<std::string> replay_paths;
static std::vector<std::vector<std::pair<int, int>>> replay_schedule;
static void replay_load()
{
    static bool loaded = false;
    if (loaded)
        return;
    loaded = true;
    std::ifstream file(std::getenv("RHOPLAN_SOLUTION"));
    nlohmann::json output;
    file >> output;
    for (auto& p : output["plannerPaths"])
    {
        std::string letters;
        for (char c : p.get<std::string>())
            if (c != ',')
                letters.push_back(c);
        replay_paths.push_back(letters);
    }
    for (auto& s : output["plannerSchedule"])
    {
        std::vector<std::pair<int, int>> log;
        std::string text = s.get<std::string>();
        size_t at = 0;
        while (at < text.size())
        {
            size_t comma = text.find(',', at);
            if (comma == std::string::npos)
                comma = text.size();
            std::string item = text.substr(at, comma - at);
            size_t colon = item.find(':');
            if (colon != std::string::npos)
                log.push_back({std::stoi(item.substr(0, colon)), std::stoi(item.substr(colon + 1))});
            at = comma + 1;
        }
        replay_schedule.push_back(log);
    }
}

void Entry::compute(int time_limit, std::vector<Action> & plan, std::vector<int> & proposed_schedule)
{
    replay_load();
    int t = env->curr_timestep;
    plan.assign(env->num_of_agents, Action::W);
    proposed_schedule.assign(env->num_of_agents, -1);
    for (int k = 0; k < env->num_of_agents; k++)
    {
        char c = t < (int)replay_paths[k].size() ? replay_paths[k][t] : 'W';
        plan[k] = c == 'F' ? Action::FW : c == 'R' ? Action::CR : c == 'C' ? Action::CCR
            : c == 'T' ? Action::NA : Action::W;
        // The proposal made at step t is logged at the update after it, t + 1.
        for (auto& entry : replay_schedule[k])
            if (entry.first <= t + 1)
                proposed_schedule[k] = entry.second;
    }
    env->curr_task_schedule = proposed_schedule;
    for (size_t i = 0; i < proposed_schedule.size(); i++)
    {
        env->goal_locations[i].clear();
        int id = proposed_schedule[i];
        if (id == -1 || env->task_pool.find(id) == env->task_pool.end())
            continue;
        auto& task = env->task_pool[id];
        env->goal_locations[i].push_back({task.locations.at(task.idx_next_loc), task.t_revealed});
    }
}

'''
open(path, "w").write(source[:start] + replay + source[end:])
PY
    cmake -S "$kit" -B "$kit/build" -DPYTHON=false -DCMAKE_BUILD_TYPE=Release > /dev/null
    make -C "$kit/build" -j2 > /dev/null
fi
kit=$(realpath "$kit")

steps=$(python3 -c "import json, sys; print(len(json.load(open(sys.argv[1]))['plannerTimes']))" "$output")
kit_output=$(mktemp --suffix .json)
trap 'rm -f "$kit_output"' EXIT
(cd "$(dirname "$problem")" && RHOPLAN_SOLUTION="$output" "$kit/build/lifelong" \
    --inputFile "$(basename "$problem")" -o "$kit_output" -s "$steps" -t 3600000 > /dev/null 2>&1)

python3 - "$output" "$kit_output" <<'PY'
import json
import sys
ours, kits = (json.load(open(p)) for p in sys.argv[1:3])
differ = [k for k in kits if k != "plannerTimes" and ours.get(k) != kits.get(k)]
if differ:
    print("the start kit's output differs in:", ", ".join(differ))
    sys.exit(1)
print(f"the start kit's output is the same, field for field ({len(kits) - 1} fields; "
      f"{kits['numTaskFinished']} tasks finished)")
PY
