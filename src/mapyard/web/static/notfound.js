// The 404 page: only the key field.
import { start } from "./common.js";

start(async () => {});
