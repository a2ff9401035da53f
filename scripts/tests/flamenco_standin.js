// SPDX-License-Identifier: GPL-3.0-or-later
//
// A stand-in for Flamenco 3 Manager's job compiler, for tests (Flamenco's Manager cannot be installed here).
// It runs a job-type script the way the Manager does (the script compiled in strict mode; the globals print,
// alert, frameChunker, frameCount, formatTimestampLocal, shellSplit and the modules author, path, process;
// JOB_TYPE read as the job type, compileJob(job) called with the submitted job) and prints what the Manager
// would store: the job type, the job's settings after compilation and the authored tasks.
//
// Behaviour kept from the Manager, as documented and as its sources show (written from those, not copied):
//   * author.Task(name, type) trims both and refuses empty ones; author.Command(name, parameters, steps);
//   * job.addTask(task) stores a copy of the task as it is then: commands or dependencies added to the task
//     afterwards are not in the job (Go copies the struct);
//   * every dependency must be a task of the job, else the job cannot be stored;
//   * `required` is not checked: no Manager code reads it (only the add-on's form does), so a job submitted through
//     the API without a required setting reaches compileJob, which must check it itself;
//   * path.basename/dirname/join/stem treat '\' as '/' and return forward slashes; join cleans like Go's
//     path.Join (empty elements dropped, '.', '..' and doubled slashes resolved, no trailing slash).
//
// Usage: node flamenco_standin.js JOB_TYPE.js SUBMITTED_JOB.json   (prints JSON; exit 1 with {"error": ...})
//        node flamenco_standin.js JOB_TYPE.js --job-type            (prints the job type only)
"use strict";
const fs = require("fs");
const vm = require("vm");
const nodePath = require("path");
const crypto = require("crypto");

const SETTING_TYPES = ["string", "int32", "float", "bool"];
const SUBTYPES = ["file_path", "dir_path", "file_name", "hashed_file_path"];
const VISIBILITY = ["visible", "hidden", "submission", "web"];

class CompileError extends Error {}

function toSlash(p) { return String(p).replace(/\\/g, "/"); }

function goClean(p) {
    if (p === "") return ".";
    const rooted = p.startsWith("/");
    const out = [];
    for (const part of p.split("/")) {
        if (part === "" || part === ".") continue;
        if (part === "..") {
            if (out.length && out[out.length - 1] !== "..") out.pop();
            else if (!rooted) out.push("..");
            continue;
        }
        out.push(part);
    }
    const joined = out.join("/");
    return rooted ? "/" + joined : (joined || ".");
}

const pathModule = {
    basename(p) {
        const s = toSlash(p);
        if (s === "") return ".";
        const trimmed = s.replace(/\/+$/, "");
        if (trimmed === "") return "/";
        return trimmed.slice(trimmed.lastIndexOf("/") + 1);
    },
    dirname(p) {
        if (p === "") return ".";
        const s = toSlash(p);
        const dir = s.slice(0, s.lastIndexOf("/") + 1);
        if (dir === "") return ".";
        return dir.length > 1 ? dir.slice(0, -1) : dir;
    },
    join(...elems) {
        const kept = elems.map(String).filter((e) => e !== "");
        return kept.length ? toSlash(goClean(kept.join("/"))) : "";
    },
    stem(p) {
        const base = pathModule.basename(p);
        const dot = base.lastIndexOf(".");
        return dot > 0 || (dot === 0 && base.length > 1) ? base.slice(0, dot) : base;
    },
};

function frameExplode(range) {
    const frames = new Set();
    for (const part of String(range).replace(/\.\./g, "-").split(",")) {
        const ends = part.split("-").map((s) => s.trim());
        const bad = () => { throw new CompileError(`invalid range "${range}": ${part}`); };
        if (ends.length === 1) {
            if (!/^[-+]?\d+$/.test(ends[0])) bad();
            frames.add(parseInt(ends[0], 10));
        } else if (ends.length === 2) {
            if (!/^\d+$/.test(ends[0]) || !/^\d+$/.test(ends[1])) bad();
            for (let f = parseInt(ends[0], 10); f <= parseInt(ends[1], 10); f++) frames.add(f);
        } else bad();
    }
    return Array.from(frames).sort((a, b) => a - b);
}

function frameMerge(frames) {
    const ranges = [];
    let start = frames[0], prev = frames[0];
    const flush = (a, b) => {
        if (a === b) ranges.push(String(a));
        else if (a + 1 === b) ranges.push(String(a), String(b));
        else ranges.push(`${a}-${b}`);
    };
    for (const f of frames.slice(1)) {
        if (f > prev + 1) { flush(start, prev); start = f; }
        prev = f;
    }
    flush(start, prev);
    return ranges.join(",");
}

function shellSplit(text) {
    const out = [];
    let cur = null, quote = null;
    for (let i = 0; i < text.length; i++) {
        const c = text[i];
        if (quote) {
            if (c === quote) quote = null;
            else if (c === "\\" && quote === '"' && i + 1 < text.length) cur += text[++i];
            else cur += c;
        } else if (c === "'" || c === '"') { quote = c; cur = cur || ""; }
        else if (c === "\\" && i + 1 < text.length) { cur = (cur || "") + text[++i]; }
        else if (/\s/.test(c)) { if (cur !== null) { out.push(cur); cur = null; } }
        else cur = (cur || "") + c;
    }
    if (quote) throw new CompileError(`shellSplit: unclosed quote in ${JSON.stringify(text)}`);
    if (cur !== null) out.push(cur);
    return out;
}

function pad(n) { return String(n).padStart(2, "0"); }

function formatTimestampLocal(t) {
    const d = t instanceof Date ? t : new Date(t);
    return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())}_` +
        `${pad(d.getHours())}${pad(d.getMinutes())}${pad(d.getSeconds())}`;
}

function plainCopy(value) { return value === undefined ? undefined : JSON.parse(JSON.stringify(value)); }

function makeTask(name, type) {
    name = String(name === undefined ? "" : name).trim();
    type = String(type === undefined ? "" : type).trim();
    if (!name) throw new CompileError("author.Task(name, type): name is required");
    if (!type) throw new CompileError("author.Task(name, type): type is required");
    const task = {
        uUID: crypto.randomUUID(), name, type, priority: 50, commands: [], dependencies: [],
        addCommand(cmd) {
            if (!cmd || typeof cmd.name !== "string") throw new CompileError("addCommand: not a command");
            task.commands.push(cmd);
        },
        addDependency(dep) {
            if (!dep || !dep.uUID) throw new CompileError("addDependency: not a task");
            task.dependencies.push(dep);
        },
    };
    return task;
}

const author = {
    Task: makeTask,
    Command(name, parameters, totalStepCount) {
        if (parameters !== undefined && (parameters === null || typeof parameters !== "object" || Array.isArray(parameters)))
            throw new CompileError(`author.Command(${name}): parameters must be an object`);
        return { name: String(name), parameters: plainCopy(parameters || {}), totalStepCount: totalStepCount || 0 };
    },
};

function checkJobType(jt, file) {
    const fail = (msg) => { throw new CompileError(`script (${file}) does not define a proper JOB_TYPE object: ${msg}`); };
    if (!jt || typeof jt !== "object") fail("missing");
    if (typeof jt.label !== "string" || !jt.label) fail("label must be a non-empty string");
    if (!Array.isArray(jt.settings)) fail("settings must be an array");
    const keys = new Set();
    for (const s of jt.settings) {
        if (!s || typeof s.key !== "string" || !s.key) fail("a setting without a key");
        if (keys.has(s.key)) fail(`setting ${s.key} defined twice`);
        keys.add(s.key);
        if (!SETTING_TYPES.includes(s.type)) fail(`setting ${s.key}: type ${s.type} is not one of ${SETTING_TYPES}`);
        if (s.subtype !== undefined && (s.type !== "string" || !SUBTYPES.includes(s.subtype)))
            fail(`setting ${s.key}: subtype ${s.subtype} (only ${SUBTYPES} on strings)`);
        if (s.visible !== undefined && !VISIBILITY.includes(s.visible))
            fail(`setting ${s.key}: visible ${s.visible} is not one of ${VISIBILITY}`);
        if (s.choices !== undefined && (s.type !== "string" || !Array.isArray(s.choices) ||
                                        !s.choices.every((c) => typeof c === "string")))
            fail(`setting ${s.key}: choices must be strings of a string setting`);
        if (s.default !== undefined) {
            const ok = { string: (v) => typeof v === "string", bool: (v) => typeof v === "boolean",
                         int32: (v) => Number.isInteger(v) && Math.abs(v) < 2 ** 31, float: (v) => typeof v === "number" }[s.type];
            if (!ok(s.default)) fail(`setting ${s.key}: default ${JSON.stringify(s.default)} is not a ${s.type}`);
            if (s.choices && !s.choices.includes(s.default)) fail(`setting ${s.key}: default not among its choices`);
        }
        if (s.eval !== undefined && typeof s.eval !== "string") fail(`setting ${s.key}: eval must be a string`);
        if (s.evalInfo !== undefined && (typeof s.evalInfo.showLinkButton !== "boolean" ||
                                         typeof s.evalInfo.description !== "string"))
            fail(`setting ${s.key}: evalInfo needs showLinkButton (bool) and description (string)`);
        for (const flag of ["required", "editable"])
            if (s[flag] !== undefined && typeof s[flag] !== "boolean") fail(`setting ${s.key}: ${flag} must be a bool`);
        if (s.propargs !== undefined && (typeof s.propargs !== "object" || Array.isArray(s.propargs)))
            fail(`setting ${s.key}: propargs must be an object`);
    }
    return plainCopy(jt);
}

function main(argv) {
    const [scriptFile, jobArg] = argv;
    if (!scriptFile || !jobArg) throw new CompileError("usage: flamenco_standin.js JOB_TYPE.js (JOB.json | --job-type)");
    const source = fs.readFileSync(scriptFile, "utf8");
    const logs = [];
    const log = (level) => (...args) => {
        const line = args.map((a) => (typeof a === "string" ? a : JSON.stringify(a))).join(" ");
        logs.push({ level, line });
        process.stderr.write(`${level}: ${line}\n`);
    };
    const sandbox = {
        print: log("print"), alert: log("alert"),
        frameChunker(range, size) {
            if (String(range).trim() === "") throw new CompileError(`invalid range "${range}": empty range`);
            if (!(size >= 1)) throw new CompileError(`invalid chunk size, must be positive number: ${size}`);
            const frames = frameExplode(String(range).trim());
            const out = [];
            for (let i = 0; i < frames.length; i += size) out.push(frameMerge(frames.slice(i, i + size)));
            return out;
        },
        frameCount: (range) => frameExplode(range).length,
        formatTimestampLocal, shellSplit,
        author, path: pathModule,
        process: { cwd: () => process.cwd(), platform: process.platform },
    };
    const context = vm.createContext(sandbox);
    const name = nodePath.basename(scriptFile);
    // The Manager compiles job-type scripts in strict mode.
    new vm.Script('"use strict";\n' + source, { filename: name }).runInContext(context);
    const jobType = vm.runInContext("typeof JOB_TYPE === 'undefined' ? undefined : JOB_TYPE", context);
    if (jobType === undefined) throw new CompileError(`script (${name}) does not define a JOB_TYPE object`);
    const checkedType = checkJobType(jobType, name);
    checkedType.name = nodePath.basename(name, ".js").replace(/_/g, "-");
    if (jobArg === "--job-type") return { job_type: checkedType };

    const compileJob = vm.runInContext("typeof compileJob === 'function' ? compileJob : undefined", context);
    if (!compileJob) throw new CompileError(`script (${name}) does not define a compileJob(job) function`);
    const submitted = JSON.parse(fs.readFileSync(jobArg, "utf8"));
    if (submitted.type !== checkedType.name)
        throw new CompileError(`job type ${submitted.type} is not ${checkedType.name}`);
    const settings = Object.assign({}, submitted.settings || {});
    const stored = [];
    const job = {
        jobID: crypto.randomUUID(), name: submitted.name, jobType: submitted.type,
        priority: submitted.priority === undefined ? 50 : submitted.priority,
        created: submitted.created ? new Date(submitted.created) : new Date(),
        settings, metadata: Object.assign({}, submitted.metadata || {}),
        addTask(task) {
            if (!task || !task.uUID) throw new CompileError("job.addTask: not a task");
            stored.push({ uuid: task.uUID, name: task.name, type: task.type, priority: task.priority,
                          commands: task.commands.map((c) => ({ name: c.name, parameters: plainCopy(c.parameters),
                                                                totalStepCount: c.totalStepCount })),
                          dependencies: task.dependencies.map((d) => d.uUID) });
        },
    };
    compileJob(job);
    const known = new Set(stored.map((t) => t.uuid));
    for (const t of stored)
        for (const d of t.dependencies)
            if (!known.has(d)) throw new CompileError(`unable to store job: task "${t.name}" depends on a task that is not in the job`);
    return { job_type: checkedType, job: { name: job.name, type: job.jobType, settings: plainCopy(job.settings) },
             tasks: stored, logs };
}

try {
    process.stdout.write(JSON.stringify(main(process.argv.slice(2)), null, 1) + "\n");
} catch (e) {
    // A script's `throw "message"` arrives as a string, as in the Manager.
    // Errors raised inside the script's context are not instances of this context's Error.
    const message = e instanceof CompileError ? e.message
        : (e !== null && typeof e === "object" && "message" in e) ? `${e.name}: ${e.message}` : String(e);
    process.stdout.write(JSON.stringify({ error: message }) + "\n");
    process.exit(1);
}
