#include "core/runner.h"

#include "core/checkpoint.h"

namespace sortflow {

Registry<CaseRunner>& case_runners() {
  static Registry<CaseRunner> registry("case kind");
  return registry;
}

void add_case_runner(const std::string& kind, CaseRunner runner) {
  if (!case_runners().contains(kind)) case_runners().add(kind, std::move(runner));
}

void declare_common_keys(CaseSchema& s, const std::vector<std::string>& kinds) {
  s.add("case.kind").string().required().choices(kinds).doc("what to run: the case runner");
  s.add("case.name").string().def_str("case").doc("a name for the run (output folder, logs)");
  s.add("case.description").string().def_str("").doc("free text");
  s.add("case.seed").integer().non_negative().def_int(1).doc("seed of every random generator");
  s.add("output.dir").string().def_str("").doc(
      "output folder, relative to the working directory; default runs/<case.name>");
  s.add("output.interval").real().positive().def(0.05).unit("s").doc(
      "simulated time between two field outputs (XDMF)");
  s.add("output.log_every").integer().min(1).def_int(50).doc(
      "steps between two progress lines when stdout is not a terminal");
  declare_checkpoint_keys(s);
}

Case load_case(const std::filesystem::path& file, const std::vector<Override>& overrides,
               const CaseRunner** runner_out) {
  Case c = Case::parse(file, overrides);
  auto kinds = case_runners().names();
  // Validate case.kind alone first: the rest of the schema depends on it.
  CaseSchema kind_only;
  declare_common_keys(kind_only, kinds);
  std::string kind;
  if (c.has("case.kind")) {
    try {
      kind = c.string("case.kind");
    } catch (const std::logic_error&) {
    }
  }
  if (!case_runners().contains(kind)) {
    // Report through the full common schema so the message names file:line and choices.
    CaseSchema common;
    declare_common_keys(common, kinds);
    CaseSchema strict;  // only case.kind, to avoid noise about the other keys
    strict.add("case.kind").string().required().choices(kinds).doc("what to run: the case runner");
    Case probe = Case::parse(file, overrides);
    try {
      probe.validate(strict);
    } catch (const InputError& e) {
      for (const auto& m : e.messages())
        if (m.rfind("case.kind", 0) == 0 || m.rfind("missing required key case.kind", 0) == 0 ||
            m.rfind("TOML", 0) == 0)
          throw InputError(m);
    }
    throw InputError("case.kind must be one of the registered kinds (" + file.string() + ")");
  }
  const CaseRunner& runner = case_runners().get(kind);
  CaseSchema schema;
  declare_common_keys(schema, kinds);
  if (runner.declare) runner.declare(schema);
  c.validate(schema);
  if (runner.check) runner.check(c);
  if (runner_out) *runner_out = &runner;
  return c;
}

}  // namespace sortflow
