//! The frame a tool's force is reported in: its cutting (or rolling), normal and side axes.

use glam::{DQuat, DVec3};
use rockcut_systems::tools::Tool;

/// The axes a tool's force is reported along, and what its components are called. Components
/// are (−F·x, F·y, F·z) for picks and meshes — cutting (resisting the motion), normal (pushing
/// the tool off the rock), side — and (F·y, −F·x, F·z) for discs: normal, rolling, side.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToolFrame {
    pub labels: [String; 3],
    /// x (cutting or rolling direction), y (away from the rock), z (side) at t = 0.
    pub axes: [DVec3; 3],
    /// Whether the axes turn with the tool's rotation (a pick on a cutterhead) or stay fixed (a
    /// rolling disc, whose body spins).
    pub turns: bool,
    pub disc: bool,
}

impl ToolFrame {
    /// The three named components of `force` (the force on the tool) now.
    pub fn components(&self, tool: &Tool, force: DVec3) -> [f64; 3] {
        let turn = if self.turns {
            tool.rotation * tool.base_rotation.inverse()
        } else {
            DQuat::IDENTITY
        };
        let [x, y, z] = self.axes.map(|a| turn * a);
        if self.disc {
            [force.dot(y), -force.dot(x), force.dot(z)]
        } else {
            [-force.dot(x), force.dot(y), force.dot(z)]
        }
    }
}
