#include <cstdio>
#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig::cli {

void register_compare(CLI::App& app) {
  struct Opts {
    InputOptions a, b;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("compare", "compare a regrowth B with the reference object A");
  c->add_option("a", o->a.path, "reference volume")->required();
  c->add_option("b", o->b.path, "rebuilt volume")->required();
  add_segment_options(c, o->a);
  add_switches(c, o->sw);
  c->callback([o] {
    o->b.threshold = o->a.threshold;
    o->b.label = o->a.label;
    Timings t;
    const AnyGrid va = read_source(o->a.source(), &t);
    const AnyGrid vb = read_source(o->b.source(), &t);
    if (geometry_of(va).dims != geometry_of(vb).dims)
      throw InvalidData("'" + o->a.path + "' and '" + o->b.path + "' have different dimensions");
    const Mask ma = segment(va, o->a.rule()), mb = segment(vb, o->b.rule());
    const Quality q = t.time("compare", [&] { return compare(ma, mb); });
    const std::size_t pa = t.time("pieces", [&] { return count_components(ma); });
    const std::size_t pb = t.time("pieces", [&] { return count_components(mb); });
    if (o->sw.json) {
      print_json({{"command", "compare"}, {"a", o->a.path}, {"b", o->b.path}, {"object", q.object},
                  {"rebuilt", q.rebuilt}, {"missing", q.missing}, {"extra", q.extra},
                  {"dice", q.dice}, {"object_pieces", pa}, {"rebuilt_pieces", pb}, {"timings", t.to_json()}});
    } else {
      std::printf("object %zu  rebuilt %zu  missing %zu  extra %zu  dice %.6f  pieces %zu -> %zu\n", q.object,
                  q.rebuilt, q.missing, q.extra, q.dice, pa, pb);
    }
  });
}

}  // namespace voxrig::cli
