// Plays one episode in each mode of `hari play` in Debian's chromium, as a person would: by
// clicking the page. Usage: node play.mjs <server url, with its ?token=…> <screenshot folder>.
// Prints a JSON
// summary on stdout; tests/play_browser.rs checks it against the server's log and trace.
import { chromium } from "playwright-core";
import path from "node:path";

const [url, shots, scenario = "modes"] = process.argv.slice(2);
if (!url || !shots) {
  console.error("usage: node play.mjs <server url> <screenshot folder> [modes|restart]");
  process.exit(2);
}
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
const browser = await chromium.launch({
  executablePath,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const summary = {};
try {
  if (scenario === "restart") {
    summary.restart = await restart(await newPage());
  } else {
    summary.agent = await playAgent(await newPage());
    summary.assist = await playAssist(await newPage());
    summary.second_tab = await secondTab(summary.assist.episode);
    summary.no_token = await noToken();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(summary));

// The server stops mid-episode and comes back: the page says what happened, and a reload goes
// on where the episode was. The test on the other end of stdin/stdout stops and restarts it.
async function restart(page) {
  const lines = readLines();
  const episode = await start(page, "agent");
  await page.click("[data-testid=ask-goal]");
  await page.waitForFunction(() => document.querySelectorAll("#history li").length === 1);
  console.log("STOP-SERVER");
  if ((await lines.next()).value !== "stopped") throw new Error("expected 'stopped'");
  await page.click("[data-testid=ask-cur]");
  await page.waitForSelector("#error:not([hidden])");
  const offline = await page.locator("#error").textContent();
  console.log("START-SERVER");
  if ((await lines.next()).value !== "started") throw new Error("expected 'started'");
  process.stdin.destroy(); // nothing more to read: let node exit once the browser closes
  await page.reload();
  await page.waitForSelector("#episode:not([hidden])");
  const resumed = await steps(page);
  await page.click("[data-testid=done]");
  await page.waitForSelector("#result:not([hidden])");
  return { episode, offline, resumed, steps: await steps(page) };
}

async function* readLines() {
  let buf = "";
  for await (const chunk of process.stdin) {
    buf += chunk;
    let k;
    while ((k = buf.indexOf("\n")) >= 0) {
      yield buf.slice(0, k).trim();
      buf = buf.slice(k + 1);
    }
  }
}

async function newPage() {
  const context = await browser.newContext({ viewport: { width: 1400, height: 900 } });
  const page = await context.newPage();
  page.on("pageerror", (e) => { throw new Error("page error: " + e.message); });
  return page;
}

async function start(page, mode) {
  await page.goto(url);
  await page.waitForSelector("#split option", { state: "attached" });
  if (page.url().includes("token=")) throw new Error("the token stays in the address bar: " + page.url());
  await page.selectOption("#mode", mode);
  await page.selectOption("#split", "val_unseen_str");
  await page.fill("#task", "0");
  await page.click("#start");
  await page.waitForSelector("#episode:not([hidden])");
  return Number(new URL(page.url()).searchParams.get("episode"));
}

async function steps(page) { return page.locator("#history li").count(); }

async function expectNoError(page) {
  if (await page.locator("#error").isVisible()) {
    throw new Error("the page shows an error: " + await page.locator("#error").textContent());
  }
}

// A person playing the agent: asks for its goal and a subgoal, walks, then declares Done.
async function playAgent(page) {
  const episode = await start(page, "agent");
  if (await page.locator("#map circle").count() !== 0) throw new Error("agent mode shows the map");
  const clicks = [];
  const click = async (sel, what) => {
    const before = await steps(page);
    await page.click(sel);
    await page.waitForFunction((n) => document.querySelectorAll("#history li").length > n, before);
    await expectNoError(page);
    clicks.push(what);
  };
  await click("[data-testid=ask-goal]", "goal");
  const goalDesc = await page.locator("#goal-desc li").allTextContents();
  await click("[data-testid=ask-sub]", "sub");
  await page.screenshot({ path: path.join(shots, "play-agent.png") });
  for (let k = 0; k < 3 && !(await page.locator("#result").isVisible()); k++) {
    await click("#moves button.move >> nth=0", "do");
  }
  while (!(await page.locator("#result").isVisible())) await click("[data-testid=done]", "done");
  await page.waitForSelector("#map circle"); // the map appears once the episode is over
  await page.screenshot({ path: path.join(shots, "play-agent-end.png") });
  return { episode, clicks, goal_desc: goalDesc, result: await page.locator("#result").textContent() };
}

// A person assisting the trained agent: drops the last feature set of every description it
// asks for, and picks a subgoal on the map (not always the suggested one).
async function playAssist(page) {
  const episode = await start(page, "assist");
  const answers = [];
  for (let k = 0; k < 60 && !(await page.locator("#result").isVisible()); k++) {
    await page.waitForSelector("#pending:not([hidden]), #result:not([hidden])");
    if (await page.locator("#result").isVisible()) break;
    const boxes = page.locator("#candidates input:checked");
    const n = await boxes.count();
    if (n > 0) {
      if (n > 1) await boxes.nth(n - 1).uncheck();
      answers.push({ kind: "describe", kept: Math.max(1, n - 1), proposed: n });
    } else {
      // Sub: click a neighbour of the suggestion's ring, or the suggestion itself every other time.
      const nodes = page.locator("#map circle.node");
      const count = await nodes.count();
      const suggested = await page.evaluate(() => state.view.pending.suggested);
      const pick = answers.length % 2 === 0 ? null : (suggested + 1 + answers.length) % count;
      if (pick !== null) await page.locator(`#map circle.node[data-node="${pick}"]`).click({ force: true });
      const chosen = await page.locator("#sub-choice").textContent();
      answers.push({ kind: "subgoal", suggested, chosen: Number(chosen.match(/viewpoint (\d+)/)[1]) });
    }
    if (answers.length === 1) await page.screenshot({ path: path.join(shots, "play-assist.png") });
    if (answers.at(-1).kind === "subgoal" && answers.filter((a) => a.kind === "subgoal").length === 1) {
      await page.screenshot({ path: path.join(shots, "play-assist-sub.png") });
    }
    const before = await steps(page);
    await page.click("#send-answer");
    await page.waitForFunction((n) => document.querySelectorAll("#history li").length > n ||
      !document.querySelector("#error").hidden, before);
    await expectNoError(page);
  }
  if (!(await page.locator("#result").isVisible())) throw new Error("the assisted episode did not end");
  return { episode, answers, result: await page.locator("#result").textContent() };
}

// A second tab (its own session storage) on the same episode is told so, and offered a takeover.
async function secondTab(episode) {
  const page = await newPage();
  const withEpisode = new URL(url); // the printed address, token included
  withEpisode.searchParams.set("episode", episode);
  await page.goto(withEpisode.href);
  await page.waitForSelector("#error:not([hidden])");
  return {
    message: await page.locator("#error").textContent(),
    takeover: await page.locator("[data-testid=takeover]").count(),
  };
}

// The page opened without the printed token: the server refuses its API calls, and the page
// says where the right address is.
async function noToken() {
  const page = await newPage();
  await page.goto(new URL(url).origin + "/");
  await page.waitForSelector("#error:not([hidden])");
  return { message: await page.locator("#error").textContent() };
}
