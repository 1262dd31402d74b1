//! A particle frame: what is drawn and stored at an output time. Only the fields the scene has
//! are present (no phase array for one phase).

use super::Simulation;

/// One named per-particle field.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Name (`velocity`, `pressure`, and `level_set` (m) in multiphase scenes).
    pub name: &'static str,
    /// Components per particle.
    pub components: usize,
    /// Values, particle-major.
    pub values: Vec<f32>,
}

/// A frame of the fluid particles.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Output index.
    pub index: u64,
    /// Step.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Positions, x0 y0 x1 y1 ... (m).
    pub positions: Vec<f32>,
    /// Float fields.
    pub fields: Vec<Field>,
    /// Phase per particle (multiphase scenes only).
    pub phase: Option<Vec<u8>>,
}

impl Frame {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len() / 2
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The frame of the current state.
    pub fn of(sim: &Simulation, index: u64) -> Frame {
        let p = &sim.parts;
        let nw = p.n_wall;
        let n = p.len() - nw;
        let mut positions = Vec::with_capacity(2 * n);
        let mut vel = Vec::with_capacity(2 * n);
        let mut pre = Vec::with_capacity(n);
        for i in nw..p.len() {
            positions.extend([p.x[i][0] as f32, p.x[i][1] as f32]);
            vel.extend([p.v[i][0] as f32, p.v[i][1] as f32]);
            pre.push(p.p[i] as f32);
        }
        let mut fields = vec![
            Field {
                name: "velocity",
                components: 2,
                values: vel,
            },
            Field {
                name: "pressure",
                components: 1,
                values: pre,
            },
        ];
        let multiphase = sim.is_multiphase();
        if multiphase {
            // The carried level set (m): the interface shape near walls and contact lines,
            // where the phase labels alone are one particle coarse.
            fields.push(Field {
                name: "level_set",
                components: 1,
                values: p.phi[nw..].iter().map(|&f| f as f32).collect(),
            });
        }
        Frame {
            index,
            step: sim.step,
            time: sim.time,
            positions,
            fields,
            phase: multiphase.then(|| p.phase[nw..].to_vec()),
        }
    }

    /// The frame as a VTK XML unstructured grid (vertex cells), readable by ParaView.
    pub fn to_vtu(&self) -> String {
        use std::fmt::Write;
        let n = self.len();
        let mut s = String::with_capacity(64 * n + 1024);
        s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
        let _ = writeln!(s, "<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray></FieldData>", self.time);
        let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
        s.push_str("<PointData>\n");
        for f in &self.fields {
            let _ = writeln!(s, "<DataArray type=\"Float32\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"ascii\">", f.name, if f.components == 2 { 3 } else { 1 });
            for i in 0..n {
                if f.components == 2 {
                    let _ = write!(s, "{} {} 0 ", f.values[2 * i], f.values[2 * i + 1]);
                } else {
                    let _ = write!(s, "{} ", f.values[i]);
                }
            }
            s.push_str("\n</DataArray>\n");
        }
        if let Some(ph) = &self.phase {
            s.push_str("<DataArray type=\"UInt8\" Name=\"phase\" format=\"ascii\">\n");
            for v in ph {
                let _ = write!(s, "{v} ");
            }
            s.push_str("\n</DataArray>\n");
        }
        s.push_str("</PointData>\n<Points>\n<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">\n");
        for i in 0..n {
            let _ = write!(
                s,
                "{} {} 0 ",
                self.positions[2 * i],
                self.positions[2 * i + 1]
            );
        }
        s.push_str("\n</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
        for i in 0..n {
            let _ = write!(s, "{i} ");
        }
        s.push_str(
            "\n</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n",
        );
        for i in 0..n {
            let _ = write!(s, "{} ", i + 1);
        }
        s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
        for _ in 0..n {
            s.push_str("1 ");
        }
        s.push_str("\n</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
        s
    }
}
