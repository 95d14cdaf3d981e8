import type { PageContext } from "../app";
import { h, setChildren } from "../dom";

export function notFoundPage(root: HTMLElement, ctx: PageContext): void {
  ctx.setTitle("Not found");
  setChildren(
    root,
    h("h1", null, "Page not found"),
    h("p", null, "There is nothing at this address. ", h("a", { href: "/patients" }, "Go to the patient list"), "."),
  );
}
