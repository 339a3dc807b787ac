//! Find the first NaN in any serialisable value, with the path of the field that holds it.
//!
//! A state restored from a file (a checkpoint) is checked with [`first_nan`] before it is used,
//! so that a damaged or hand-edited file gives an error naming the field
//! (`fjoint.state[12].elements[3].normal_force`) instead of a silent NaN in the results. The
//! value is walked through its `Serialize` implementation: struct fields by name, sequence and
//! tuple elements by index, map values by `[key]` when the key is a string or a number.
//! Infinities are not reported (some fields hold them on purpose: a strength without limit,
//! a peak not yet seen).

use serde::ser::{self, Serialize};

/// The path (`a.b[3].c`) and value of the first NaN found in `value`, or `None`.
///
/// ```
/// #[derive(serde::Serialize)]
/// struct S { a: f64, b: Vec<f64> }
/// let s = S { a: 1.0, b: vec![0.0, f64::NAN] };
/// assert_eq!(gtm_core::finite::first_nan(&s), Some("b[1]".to_string()));
/// assert_eq!(gtm_core::finite::first_nan(&S { a: 1.0, b: vec![] }), None);
/// ```
pub fn first_nan<T: Serialize + ?Sized>(value: &T) -> Option<String> {
    let mut w = Walker {
        path: Vec::new(),
        found: None,
    };
    // The walker's only error is "found": the serialisation stops at the first NaN.
    let _ = value.serialize(&mut w);
    w.found
}

/// One step of a path: a field name or an index.
enum Step {
    Field(&'static str),
    Index(usize),
    Key(String),
}

struct Walker {
    path: Vec<Step>,
    found: Option<String>,
}

impl Walker {
    fn path_string(&self) -> String {
        let mut s = String::new();
        for p in &self.path {
            match p {
                Step::Field(f) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(f);
                }
                Step::Index(i) => s.push_str(&format!("[{i}]")),
                Step::Key(k) => s.push_str(&format!("[{k}]")),
            }
        }
        s
    }

    fn float(&mut self, v: f64) -> Result<(), Found> {
        if v.is_nan() {
            self.found = Some(self.path_string());
            Err(Found)
        } else {
            Ok(())
        }
    }

    fn nested<T: Serialize + ?Sized>(&mut self, step: Step, value: &T) -> Result<(), Found> {
        self.path.push(step);
        let r = value.serialize(&mut *self);
        self.path.pop();
        r
    }
}

/// The walk stopped: a NaN was found (or a type the walker does not know, which cannot happen
/// with serde's data model).
#[derive(Debug)]
struct Found;

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("NaN found")
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: std::fmt::Display>(_msg: T) -> Self {
        Found
    }
}

/// Sequence-like compounds: elements by index.
struct Seq<'a> {
    w: &'a mut Walker,
    i: usize,
}

/// Struct-like compounds: fields by name.
struct Fields<'a> {
    w: &'a mut Walker,
}

/// Maps: values by key (the key's text when it is a string or number).
struct Map<'a> {
    w: &'a mut Walker,
    key: String,
}

macro_rules! ok_scalars {
    ($($f:ident: $t:ty),*) => {
        $(fn $f(self, _v: $t) -> Result<(), Found> { Ok(()) })*
    };
}

impl<'a> ser::Serializer for &'a mut Walker {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Seq<'a>;
    type SerializeTuple = Seq<'a>;
    type SerializeTupleStruct = Seq<'a>;
    type SerializeTupleVariant = Seq<'a>;
    type SerializeMap = Map<'a>;
    type SerializeStruct = Fields<'a>;
    type SerializeStructVariant = Fields<'a>;

    ok_scalars!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
        serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32,
        serialize_u64: u64, serialize_char: char, serialize_str: &str, serialize_bytes: &[u8]);

    fn serialize_f32(self, v: f32) -> Result<(), Found> {
        self.float(v as f64)
    }
    fn serialize_f64(self, v: f64) -> Result<(), Found> {
        self.float(v)
    }
    fn serialize_none(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _n: &'static str,
        _i: u32,
        _v: &'static str,
    ) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _i: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        self.nested(Step::Field(variant), value)
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<Seq<'a>, Found> {
        Ok(Seq { w: self, i: 0 })
    }
    fn serialize_tuple(self, _len: usize) -> Result<Seq<'a>, Found> {
        Ok(Seq { w: self, i: 0 })
    }
    fn serialize_tuple_struct(self, _name: &'static str, _len: usize) -> Result<Seq<'a>, Found> {
        Ok(Seq { w: self, i: 0 })
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _i: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Seq<'a>, Found> {
        Ok(Seq { w: self, i: 0 })
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Map<'a>, Found> {
        Ok(Map {
            w: self,
            key: String::new(),
        })
    }
    fn serialize_struct(self, _name: &'static str, _len: usize) -> Result<Fields<'a>, Found> {
        Ok(Fields { w: self })
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _i: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Fields<'a>, Found> {
        Ok(Fields { w: self })
    }
}

impl Seq<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let i = self.i;
        self.i += 1;
        self.w.nested(Step::Index(i), value)
    }
}

macro_rules! seq_impl {
    ($tr:ident, $m:ident) => {
        impl ser::$tr for Seq<'_> {
            type Ok = ();
            type Error = Found;
            fn $m<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
                self.element(value)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        }
    };
}
seq_impl!(SerializeSeq, serialize_element);
seq_impl!(SerializeTuple, serialize_element);
seq_impl!(SerializeTupleStruct, serialize_field);
seq_impl!(SerializeTupleVariant, serialize_field);

macro_rules! fields_impl {
    ($tr:ident) => {
        impl ser::$tr for Fields<'_> {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                value: &T,
            ) -> Result<(), Found> {
                self.w.nested(Step::Field(key), value)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        }
    };
}
fields_impl!(SerializeStruct);
fields_impl!(SerializeStructVariant);

/// Renders a map key that is a string or a number; anything else as `?`.
struct KeyText(Option<String>);

impl ser::SerializeMap for Map<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Found> {
        let mut k = KeyText(None);
        key.serialize(&mut k).ok();
        self.key = k.0.unwrap_or_else(|| "?".into());
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let key = std::mem::take(&mut self.key);
        self.w.nested(Step::Key(key), value)
    }
    fn end(self) -> Result<(), Found> {
        Ok(())
    }
}

impl ser::Serializer for &mut KeyText {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = ser::Impossible<(), Found>;
    type SerializeTuple = ser::Impossible<(), Found>;
    type SerializeTupleStruct = ser::Impossible<(), Found>;
    type SerializeTupleVariant = ser::Impossible<(), Found>;
    type SerializeMap = ser::Impossible<(), Found>;
    type SerializeStruct = ser::Impossible<(), Found>;
    type SerializeStructVariant = ser::Impossible<(), Found>;

    fn serialize_str(self, v: &str) -> Result<(), Found> {
        self.0 = Some(format!("{v:?}"));
        Ok(())
    }
    fn serialize_u64(self, v: u64) -> Result<(), Found> {
        self.0 = Some(v.to_string());
        Ok(())
    }
    fn serialize_i64(self, v: i64) -> Result<(), Found> {
        self.0 = Some(v.to_string());
        Ok(())
    }
    fn serialize_u32(self, v: u32) -> Result<(), Found> {
        self.serialize_u64(v as u64)
    }
    fn serialize_i32(self, v: i32) -> Result<(), Found> {
        self.serialize_i64(v as i64)
    }
    fn serialize_u16(self, v: u16) -> Result<(), Found> {
        self.serialize_u64(v as u64)
    }
    fn serialize_i16(self, v: i16) -> Result<(), Found> {
        self.serialize_i64(v as i64)
    }
    fn serialize_u8(self, v: u8) -> Result<(), Found> {
        self.serialize_u64(v as u64)
    }
    fn serialize_i8(self, v: i8) -> Result<(), Found> {
        self.serialize_i64(v as i64)
    }
    ok_scalars!(serialize_bool: bool, serialize_f32: f32, serialize_f64: f64,
        serialize_char: char, serialize_bytes: &[u8]);
    fn serialize_none(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_variant(
        self,
        _n: &'static str,
        _i: u32,
        v: &'static str,
    ) -> Result<(), Found> {
        self.0 = Some(v.to_string());
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _i: u32,
        _variant: &'static str,
        _value: &T,
    ) -> Result<(), Found> {
        Err(Found)
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<Self::SerializeSeq, Found> {
        Err(Found)
    }
    fn serialize_tuple(self, _len: usize) -> Result<Self::SerializeTuple, Found> {
        Err(Found)
    }
    fn serialize_tuple_struct(
        self,
        _name: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeTupleStruct, Found> {
        Err(Found)
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _i: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeTupleVariant, Found> {
        Err(Found)
    }
    fn serialize_map(self, _len: Option<usize>) -> Result<Self::SerializeMap, Found> {
        Err(Found)
    }
    fn serialize_struct(
        self,
        _name: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeStruct, Found> {
        Err(Found)
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _i: u32,
        _variant: &'static str,
        _len: usize,
    ) -> Result<Self::SerializeStructVariant, Found> {
        Err(Found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Inner {
        x: f64,
        v: Vec3,
    }

    #[derive(Serialize)]
    enum Kind {
        A(Inner),
        B { y: f64 },
        C,
    }

    #[derive(Serialize)]
    struct Outer {
        name: String,
        items: Vec<Inner>,
        kinds: Vec<Kind>,
        map: BTreeMap<String, f64>,
        opt: Option<(u32, f64)>,
    }

    fn outer() -> Outer {
        Outer {
            name: "o".into(),
            items: vec![
                Inner {
                    x: 1.0,
                    v: Vec3::ONE,
                },
                Inner {
                    x: f64::INFINITY,
                    v: Vec3::ZERO,
                },
            ],
            kinds: vec![
                Kind::C,
                Kind::A(Inner { x: 0.0, v: Vec3::X }),
                Kind::B { y: 2.0 },
            ],
            map: [("k".to_string(), 3.0)].into_iter().collect(),
            opt: Some((1, 4.0)),
        }
    }

    #[test]
    fn finite_values_and_infinities_pass() {
        assert_eq!(first_nan(&outer()), None);
    }

    #[test]
    fn the_path_of_the_first_nan_is_named() {
        let mut o = outer();
        o.items[1].v.y = f64::NAN;
        assert_eq!(first_nan(&o).as_deref(), Some("items[1].v[1]"));
        let mut o = outer();
        o.kinds[1] = Kind::A(Inner {
            x: f64::NAN,
            v: Vec3::X,
        });
        assert_eq!(first_nan(&o).as_deref(), Some("kinds[1].A.x"));
        let mut o = outer();
        o.kinds[2] = Kind::B { y: f64::NAN };
        assert_eq!(first_nan(&o).as_deref(), Some("kinds[2].y"));
        let mut o = outer();
        o.map.insert("k".into(), f64::NAN);
        assert_eq!(first_nan(&o).as_deref(), Some("map[\"k\"]"));
        let mut o = outer();
        o.opt = Some((1, f64::NAN));
        assert_eq!(first_nan(&o).as_deref(), Some("opt[1]"));
        // The first one in serialisation order.
        let mut o = outer();
        o.items[0].x = f64::NAN;
        o.items[1].x = f64::NAN;
        assert_eq!(first_nan(&o).as_deref(), Some("items[0].x"));
    }
}
