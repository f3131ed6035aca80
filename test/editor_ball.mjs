// The ball-jointed character in the editor's 3D preview, run by test/test_editor_browser_ball.py:
//
//   node test/editor_ball.mjs CONFIG.json
//
// CONFIG: {"url": URL, "links": [...], "screenshot": PATH, "timeout_s": 110}
// The editor runs without ROS on the ball character. The script waits for the robot to load
// and the preview to move, then reads, in one go, the joint values the page shows and where
// urdf-loader puts the given links (the pytest side checks them against Pinocchio).
import fs from "node:fs";
import { STEP_MS, check, firstPage, runInBrowser, sleep, stepper, until } from "./editor_browser_lib.mjs";

const config = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));

async function run(context, result) {
  const step = stepper(result);
  const page = await firstPage(context);
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  step("open the editor and the wave");
  await page.goto(config.url);
  await page.getByTestId("graph-editor").waitFor();
  await page.getByTestId("file-picker").selectOption("wave.yaml");
  await until(() => page.evaluate(() => window.motionGraphPreview?.robotLoaded()), STEP_MS, "the robot in the preview");
  result.links = await page.evaluate(() => window.motionGraphPreview.robotLinks());
  step("the preview moves: the person walks up and the character waves");
  await until(async () => (await page.getByTestId("current-state").innerText()).includes("wave"), 60_000, "the wave");
  await sleep(1500);
  step("joint values and link positions, read together");
  result.sample = await page.evaluate((names) => {
    const s = window.motionGraphPreview;
    return { joints: s.liveJoints(), links: Object.fromEntries(names.map((n) => [n, s.linkPosition(n)])) };
  }, config.links);
  check(Object.keys(result.sample.joints).length > 0, "no joint values reached the page");
  await page.mouse.move(5, 5);
  await page.screenshot({ path: config.screenshot });
  result.page_errors = errors;
}

await runInBrowser(config, run);
