// Drives a real splinetrack server with the types openapi-typescript generated from its OpenAPI
// document (schema.d.ts, written by ../run.sh): solve a worked example, read it back, its
// controller, its trajectory as JSON and CSV, its picture, and a refusal. Every request body and
// every answer is typed by the document; `tsc` checks this file before `node` runs it.
// Usage: node drive.js BASE_URL EXAMPLE_JSON

import { readFileSync } from "node:fs";
import type { components, operations } from "./schema.js";

type Schemas = components["schemas"];
type Ok<Op extends keyof operations, Media extends string> =
  operations[Op]["responses"] extends { 200: { content: infer C } }
    ? C extends Record<Media, infer T> ? T : never
    : never;

const [base = "", example = ""] = process.argv.slice(2);
if (!base || !example) throw new Error("usage: node drive.js BASE_URL EXAMPLE_JSON");

async function call<T>(path: string, init?: RequestInit): Promise<[number, T]> {
  const r = await fetch(base + path, init);
  const type = r.headers.get("content-type") ?? "";
  const body = type.includes("json") ? await r.json() : await r.text();
  return [r.status, body as T];
}

function check(what: string, ok: boolean, detail: unknown = ""): void {
  if (!ok) throw new Error(`${what}: ${JSON.stringify(detail)}`);
  console.log(`ok: ${what}`);
}

function post(body: unknown): RequestInit {
  return { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) };
}

async function main(): Promise<void> {
  const scenario: Schemas["ScenarioDoc"] = JSON.parse(readFileSync(example, "utf8"));
  const [status, solved] = await call<Ok<"solve", "application/json">>("/v1/scenarios", post(scenario));
  check("the worked example is certified", status === 200 && solved.status === "certified", solved);
  const id: string = solved.id;

  const [, fetched] = await call<Ok<"fetch", "application/json">>(`/v1/scenarios/${id}`);
  check("it is stored under its id", fetched.id === id, fetched.id);

  const [, bundle] = await call<Ok<"controller", "application/json">>(`/v1/scenarios/${id}/controller`);
  check("its controller has a segment a cell", bundle.segments.length === scenario.cells.length, bundle.segments.length);

  const [, table] = await call<Ok<"trajectory", "application/json">>(`/v1/scenarios/${id}/trajectory?dt=0.5`);
  const [, csv] = await call<Ok<"trajectory_csv", "text/csv">>(`/v1/scenarios/${id}/trajectory.csv?dt=0.5`);
  const rows: string[] = csv.trim().split("\n");
  check("the CSV has the JSON's columns", rows[0] === table.columns.join(","), rows[0]);
  check("and its samples", rows.length - 1 === table.samples.length, rows.length);

  const [, svg] = await call<Ok<"plot", "image/svg+xml">>(`/v1/scenarios/${id}/plot.svg`);
  check("its picture is SVG", svg.includes("<svg"), svg.slice(0, 80));

  const bad: Schemas["ScenarioDoc"] = { ...scenario, segments: [] };
  const [refused, problem] = await call<Schemas["Problem"]>("/v1/scenarios", post(bad));
  check("a bad scenario is a 422 problem with pointers", refused === 422 && (problem.errors ?? []).length > 0, problem);
}

main().catch((e: unknown) => {
  console.error(String(e));
  process.exit(1);
});
