// What the live display's browser checks share: failing with the check's name, the first line a
// child process prints that matches a pattern, and a watcher of a page's console errors, page
// errors and requests to other hosts.

// A function that fails the check `name` with a message.
export function failer(name) {
  return (msg) => {
    console.error(`${name}: ${msg}`);
    process.exitCode = 1;
    throw new Error(msg);
  };
}

// The first match of `re` in what `child` prints, within 20 s.
export function firstLine(child, re, what) {
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error(`${what}: nothing within 20 s: ${out}`)), 20000);
    child.stdout.on("data", (d) => {
      out += d;
      const m = out.match(re);
      if (m) { clearTimeout(timer); resolve(m); }
    });
    child.on("exit", (code) => reject(new Error(`${what} exited with ${code}: ${out}`)));
  });
}

// A watcher that records into `problems` a page's console errors and warnings, its page errors
// and its requests to hosts other than `host`.
export function pageWatcher(problems, host) {
  return (page, name) => {
    page.on("console", (m) => { if (m.type() === "error" || m.type() === "warning") problems.push(`${name} console ${m.type()}: ${m.text()}`); });
    page.on("pageerror", (e) => problems.push(`${name} page error: ${e.message}`));
    page.on("request", (r) => { if (new URL(r.url()).host !== host) problems.push(`${name} request: ${r.url()}`); });
  };
}
