// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type "coverbal-bake": bakes Coverbal's speech links of many shots (.blend files) on a Flamenco
// farm. Needs Flamenco 3.3 or newer (the Workers' "exec" command). Copy this file into the `scripts` folder next
// to `flamenco-manager` (docs/farm.md).
//
// Tasks, shaped by the Manager's rules (a task runs only when every task it depends on completed; a failed task is
// retried on up to 3 Workers; a job fails when at least 10 % of its tasks failed):
//   * one "bake" task per `shots_per_task` shots runs `coverbal bake` (or the add-on's driver in a plain Blender)
//     with a report of its own, through `coverbal_farm.py task`, which completes whenever the bake ran its course:
//     failed shots are in its report, and a bake that died leaves none, which the merge turns into failed entries;
//   * "merge-reports" runs after every bake task and writes the job's report (docs/batch.md format), one entry
//     per shot, and completes;
//   * "verdict" tasks (ceil((bake tasks + 1) / 9) of them, so that their failure is at least 10 % of the job's
//     tasks) read the merged report and fail when a shot failed: the job then fails, with its report written.
// So a TD always gets one merged report naming every failed shot, and the job's state says whether all baked.
//
// Manager variables used (flamenco-manager.yaml, `variables:`): {coverbal} the coverbal binary,
// {coverbalfarm} scripts/farm/coverbal_farm.py, {blender} Blender, and for runner "blender"
// {coverbaldriver} the add-on's driver coverbal/blender/batch.py.

const JOB_TYPE = {
    label: "Coverbal Bake",
    description: "Bake speech gestures of many shots with coverbal bake, one task per shot or group of shots",
    settings: [
        { key: "shots_dir", type: "string", subtype: "dir_path", eval: "bpy.path.abspath('//')",
          description: "Folder of the shots (one path, so the Manager converts it between platforms)" },
        { key: "shots", type: "string", required: true,
          eval: "';'.join(sorted(p.name for p in Path(abspath(bpy.data.filepath)).parent.glob('*.blend')))",
          evalInfo: { showLinkButton: true, description: "Every .blend file in this file's folder" },
          description: "Shots to bake, separated by ';': names in the shots folder, or absolute paths (on one-platform farms)" },
        { key: "output_dir", type: "string", subtype: "dir_path", eval: "bpy.path.abspath('//baked')",
          description: "Folder the baked shots are saved to, under their own names (unused with In Place)" },
        { key: "in_place", type: "bool", default: false,
          description: "Save each shot over its source (atomically, keeping Blender's .blend1 backup)" },
        { key: "shots_per_task", type: "int32", default: 1, propargs: { min: 1, max: 10000 },
          visible: "submission", description: "Shots baked by one task (one after another, or --jobs at once)" },
        { key: "jobs", type: "int32", default: 1, propargs: { min: 1, max: 256 }, visible: "submission",
          description: "Blender processes per task (coverbal bake --jobs); at most the shots of the task" },
        { key: "links", type: "string", default: "",
          description: "Bake only these links, ARMATURE or ARMATURE:STRIP separated by ';' (empty: every link)" },
        { key: "model", type: "string", subtype: "file_path", default: "",
          description: "Model file for every link (empty: each link's own model)" },
        { key: "seed", type: "int32", default: -1, propargs: { min: -1 },
          description: "Seed for every link (-1: each link's own seed)" },
        { key: "force", type: "bool", default: false, description: "Bake shots whose bake is up to date too" },
        { key: "runner", type: "string", choices: ["coverbal", "blender"], default: "coverbal",
          visible: "submission",
          description: "coverbal: the coverbal bake command; blender: the add-on's driver in a plain Blender" },
        { key: "report_root", type: "string", subtype: "dir_path", required: true,
          eval: "bpy.path.abspath('//coverbal_reports')", visible: "submission",
          description: "Folder for the job's report and its tasks' reports (on the shared storage)" },
        { key: "report", type: "string", subtype: "file_path", editable: false, visible: "web", default: "",
          description: "The job's merged report (set when the job is compiled)" },
        { key: "coverbal_exe", type: "string", default: "{coverbal}", visible: "hidden" },
        { key: "farm_tool", type: "string", default: "{coverbalfarm}", visible: "hidden" },
        { key: "blender_exe", type: "string", default: "{blender}", visible: "hidden" },
        { key: "blender_driver", type: "string", default: "{coverbaldriver}", visible: "hidden" },
    ]
};

function compileJob(job) {
    const settings = withDefaults(job.settings);
    // A name is joined to the shots folder; an absolute path stays as it is (the Manager converts only a path at
    // the start of a setting between platforms, so a list of absolute paths suits one-platform farms only).
    const shots = splitList(settings.shots).map((s) =>
        settings.shots_dir && !isAbsolute(s) ? path.join(settings.shots_dir, s) : s);
    if (shots.length == 0) {
        throw "coverbal-bake: no shots given (setting 'shots': .blend names or paths separated by ';')";
    }
    const seen = {};
    for (const shot of shots) {
        requireAbsolute("shot", shot);
        if (!shot.toLowerCase().endsWith(".blend")) {
            throw `coverbal-bake: "${shot}" is not a .blend file`;
        }
        if (seen[shot]) {
            throw `coverbal-bake: "${shot}" is given twice`;
        }
        seen[shot] = true;
    }
    if (!settings.in_place) {
        if (!settings.output_dir) {
            throw "coverbal-bake: give an output folder (output_dir) or choose In Place";
        }
        requireAbsolute("output_dir", settings.output_dir);
    }
    requireAbsolute("report_root", settings.report_root);
    const perTask = Math.max(1, Math.floor(settings.shots_per_task));
    const jobs = Math.max(1, Math.floor(settings.jobs));
    if (settings.runner != "coverbal" && settings.runner != "blender") {
        throw `coverbal-bake: unknown runner "${settings.runner}" (coverbal or blender)`;
    }

    const runName = `${safeName(job.name)}_${formatTimestampLocal(job.created)}`;
    const partsDir = path.join(settings.report_root, runName);
    const report = path.join(settings.report_root, `${runName}.json`);
    job.settings.report = report;  // shown in the web interface

    const mergeArgs = ["merge", "-o", report, "--exit-zero"];
    const bakeTasks = [];
    const groups = chunk(shots, perTask);
    groups.forEach((group, i) => {
        const number = ("000" + (i + 1)).slice(-Math.max(4, String(i + 1).length));
        const partReport = path.join(partsDir, `task-${number}.json`);
        const label = group.length == 1 ? path.stem(group[0]) : `${path.stem(group[0])}..${path.stem(group[group.length - 1])}`;
        const task = author.Task(`bake-${number} ${label}`, "blender");
        task.addCommand(author.Command("exec", {
            exe: settings.farm_tool,
            args: ["task", "--report", partReport, "--"].concat(bakeCommand(settings, group, jobs, partReport)),
        }));
        bakeTasks.push(task);
        mergeArgs.push("--part", partReport);
        Array.prototype.push.apply(mergeArgs, group);
    });

    const merge = author.Task("merge-reports", "misc");
    merge.addCommand(author.Command("exec", { exe: settings.farm_tool, args: mergeArgs }));
    for (const task of bakeTasks) {
        job.addTask(task);
        merge.addDependency(task);
    }
    job.addTask(merge);
    // Enough verdicts that all of them failing is at least 10 % of the job's tasks: 9 v >= bake tasks + 1.
    const verdicts = Math.ceil((bakeTasks.length + 1) / 9);
    for (let i = 1; i <= verdicts; i++) {
        const verdict = author.Task(`verdict-${i}`, "misc");
        verdict.addCommand(author.Command("exec", { exe: settings.farm_tool, args: ["verdict", report] }));
        verdict.addDependency(merge);
        job.addTask(verdict);
    }
    print(`coverbal-bake: ${shots.length} shot(s) in ${bakeTasks.length} task(s), report ${report}`);
}

// The command line of one bake task (every element a string: the Manager expands {variables} in strings only).
function bakeCommand(settings, group, jobs, partReport) {
    const options = settings.in_place ? ["--in-place"] : ["--output-dir", settings.output_dir];
    for (const link of splitList(settings.links)) {
        options.push("--link", link);
    }
    if (settings.model) {
        options.push("--model", settings.model);
    }
    if (settings.seed >= 0) {
        options.push("--seed", String(Math.floor(settings.seed)));
    }
    if (settings.force) {
        options.push("--force");
    }
    options.push("--report", partReport);
    if (settings.runner == "blender") {
        // The plain Blender form of docs/batch.md: one Blender bakes the group one shot after another.
        return [settings.blender_exe, "-b", "--factory-startup", "--python-exit-code", "1",
                "--python", settings.blender_driver, "--"].concat(group, options);
    }
    return [settings.coverbal_exe, "bake"].concat(group, options,
        ["--jobs", String(Math.min(jobs, group.length)), "--blender", settings.blender_exe, "--progress", "text"]);
}

// Submitted settings over JOB_TYPE's defaults (a job submitted through the API may leave settings out).
function withDefaults(submitted) {
    const out = {};
    for (const setting of JOB_TYPE.settings) {
        if (submitted[setting.key] !== undefined && submitted[setting.key] !== null) {
            out[setting.key] = submitted[setting.key];
        } else if (setting.default !== undefined) {
            out[setting.key] = setting.default;
        } else if (setting.required) {
            throw `coverbal-bake: the setting "${setting.key}" is required`;
        } else {
            out[setting.key] = setting.type == "bool" ? false : "";
        }
    }
    return out;
}

function splitList(text) {
    return String(text || "").split(/[;\n]/).map((s) => s.trim()).filter((s) => s.length > 0);
}

// Absolute on the workers: "/...", "C:\..." / "C:/...", or a Manager variable such as "{shared}/...".
function isAbsolute(value) {
    return /^(\/|[A-Za-z]:[\\/]|\{[A-Za-z0-9_]+\})/.test(value);
}

function requireAbsolute(what, value) {
    if (!isAbsolute(value)) {
        throw `coverbal-bake: ${what} "${value}" is not an absolute path (workers run elsewhere)`;
    }
}

function safeName(name) {
    const cleaned = String(name || "coverbal-bake").replace(/[^A-Za-z0-9._-]+/g, "_").replace(/^[._]+/, "");
    return cleaned || "coverbal-bake";
}

function chunk(items, size) {
    const out = [];
    for (let i = 0; i < items.length; i += size) {
        out.push(items.slice(i, i + size));
    }
    return out;
}
