#include <iostream>

#include "common.hpp"
#include "voxrig/core/segment.hpp"

namespace voxrig::cli {

void register_convert(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("convert",
                               "read a volume (a DICOM folder, a TIFF stack, raw samples, ...) and write it in "
                               "another format, voxel type and geometry kept (or the object as a 0/1 mask with "
                               "--threshold/--label)");
  c->add_option("input", o->in.path, "input volume, DICOM folder or TIFF stack")->required();
  c->add_option("-o,--output", o->out, "output volume (.nrrd, .nii.gz, .mha, .vdb, .raw, ...)")->required();
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    format_from_path(o->out);
    Timings t;
    AnyGrid v = read_source(o->in.source(), &t);
    // With --threshold or --label: the object as a uint8 0/1 mask.
    if (o->in.threshold || o->in.label) v = t.time("segment", [&] { return AnyGrid(segment(v, o->in.rule())); });
    t.time("write", [&] { write_volume(o->out, v); });
    if (o->sw.json)
      print_json({{"command", "convert"}, {"input", o->in.path}, {"output", o->out},
                  {"type", to_string(type_of(v))}, {"grid", geometry_json(geometry_of(v))}, {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
